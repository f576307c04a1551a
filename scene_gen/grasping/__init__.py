"""Grasp planning and validation on generated scenes: scene -> `toolkit.grasp` inputs, and `tabletop grasp`."""
