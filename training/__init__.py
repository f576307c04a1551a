"""Segmentation models, training, inference and evaluation (Point Transformer + MNFS).

Nothing is here yet: the model arrives with its own issue. The package exists so the layout and
the one-way dependency rule (`toolkit` <- `loaders` <- `training`) are fixed from the start.
"""
