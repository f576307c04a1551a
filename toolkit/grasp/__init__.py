"""Grasp planning and MuJoCo grasp validation from plain data (meshes, hulls, masses, point clouds).

Modules: `frames` (the grasp frame convention: TCP between the pads, +z approach, +x closing),
`gripper` (GripperModel, the parametric ParallelJawGripper, measure_gripper), `mjcf_gripper`
(any MJCF gripper through a YAML/JSON spec file), `planner` (primitive fits, antipodal sampling,
collision filtering, scoring), `world` (the trial's MuJoCo world), `trial` (one trial's protocol
and reason codes), `validate` (many trials over worker processes; JSON/CSV results).
Nothing here imports scene_gen or loaders; MuJoCo and SciPy are imported when first used.
"""
