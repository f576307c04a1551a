"""Segmentation models and their training (Point Transformer + MNFS), inference and evaluation."""
