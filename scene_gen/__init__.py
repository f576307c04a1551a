"""Synthetic tabletop scenes: assets, scene composition, sensor simulation, fusion, dataset runs."""
