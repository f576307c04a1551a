"""Fusion of rendered views into labelled point clouds."""
