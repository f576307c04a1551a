"""RGB-D frames without torch: intrinsics JSON (`intrinsics`), colour / 16-bit depth images (`images`),
support-plane levelling (`level`), and single frames as levelled point clouds (`frame`).

`scene_gen.fusion` re-exports the first three under their old names; `training` reads single frames
through `frame` (training may import only toolkit and loaders).
"""
