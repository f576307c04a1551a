"""Visualisation: rerun recordings built from plain numpy data (see `toolkit.vis.rerun_log`)."""
