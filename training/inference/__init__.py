"""Inference: `tabletop segment` and the Segmenter behind it (network + instance stage, full resolution)."""
