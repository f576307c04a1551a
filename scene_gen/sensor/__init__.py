"""Sensor simulation: camera trajectories and renderers."""
