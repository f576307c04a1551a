"""Per-view outputs of generated scenes (issue 18): visibility, RGB-D frames with labels, BOP, COCO (and their writer).

Modules: `amodal` (objects ray cast alone over their box), `visibility` (per object and view: pixel counts,
visible fraction, occlusion class; views seeing each cloud point), `frames`, `coco`, `bop`, `png` (a fast
PNG encoder), `writer` (the layout under the dataset root, atomic per scene; run-level files at the end).
"""
