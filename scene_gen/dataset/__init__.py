"""Dataset runs: configs, presets and the per-scene pipeline."""
