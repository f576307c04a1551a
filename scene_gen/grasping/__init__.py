"""Grasp planning and MuJoCo grasp validation, from plain data and on generated scenes.

Plain-data modules (meshes, hulls, masses, point clouds in; no scene files needed): `frames` (the grasp
frame convention: TCP between the pads, +z approach, +x closing), `gripper` (GripperModel, the parametric
ParallelJawGripper, measure_gripper), `mjcf_gripper` (any MJCF gripper through a YAML/JSON spec file),
`planner` (antipodal sampling, collision filtering, scoring) with `primitives` (box/cylinder/sphere fits),
`world` (the trial's MuJoCo world), `trial` (one trial's protocol and reason codes), `validate` (many
trials over worker processes; JSON/CSV results).

Scene-side modules: `scene_model` (a scene file -> the inputs above), `evaluate` (plan + validate a
scene), `cli` (`tabletop grasp`). MuJoCo and SciPy are imported when first used.
"""
