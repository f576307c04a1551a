"""Non-learned baselines (`geometric`: support-plane removal + Euclidean clustering)."""
