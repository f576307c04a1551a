"""Any MJCF parallel gripper as a `GripperModel`, described by a small spec file (YAML or JSON).

Spec file (keys; lengths in metres; paths relative to the spec file):

    name: my_gripper                  # optional, default: the MJCF file's stem
    mjcf: gripper.xml                 # the gripper alone: its worldbody holds the root body
    root_body: base                   # optional, default: the worldbody's first body
    actuator: fingers                 # the actuator that opens and closes the fingers
    ctrl_open: 0.04                   # its control value for fully open ...
    ctrl_close: 0.0                   # ... and for fully closed
    tcp: {site: pinch}                # the tool centre point: a site, or {body: name}; it must not move
                                      # with the fingers
    pads: [left_pad, right_pad]       # the geoms that touch the object (at least one per finger), or
                                      # {geoms: [...], bodies: [...], classes: [...]}: a body stands for
                                      # all its collision geoms, a class for the collision geoms of that
                                      # default class (unnamed geoms are fine: Menagerie's are)
    grasp_frame:                      # our grasp frame in the TCP frame (T_tcp_from_grasp), optional:
      position: [0, 0, 0]             #   where our TCP is in the TCP frame
      axes: {approach: z, closing: y} #   which TCP-frame axes are our approach (+z) and closing (+x) axes,
                                      #   or rotation: [[...], [...], [...]] (columns: our x, y, z), or
                                      #   quat_wxyz: [w, x, y, z]
    force_limit: 40                   # optional: the actuator's force range becomes [-40, 40] N
    squeeze_force: 70                 # optional: the pad force (N per finger) to squeeze with; a weak
                                      # position servo is stiffened and force-limited so that the pads
                                      # press with this (measured on a probe block; not with force_limit)
    pad_friction: 1.0                 # optional: the pads' sliding friction

Meshes or textures the MJCF names by file are read (relative to the MJCF file, its compiler's
meshdir/texturedir/assetdir, wherever the process runs) and carried with the model (and into the
trial world it is attached to), so worker processes need no files. The gripper's own `<option>`
settings are kept in the trial world where they do not conflict with it (`world.merge_options`).
`gripper_model_from_xml` builds the same from an XML string and a mapping of the spec's keys.
"""

from __future__ import annotations

import json
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from scene_gen.grasping.frames import T_theirs_from_ours, invert, pose_from, rotation_from_quat
from scene_gen.grasping.gripper import GripperModel, measure_gripper, parse_gripper_xml
from toolkit.errors import ContractError, FormatError

SPEC_KEYS = ("name", "mjcf", "root_body", "actuator", "ctrl_open", "ctrl_close", "tcp", "pads", "grasp_frame",
             "force_limit", "pad_friction", "squeeze_force", "format", "version")


def read_spec_file(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The spec file's mapping (YAML, or JSON for a .json file); FormatError naming the file otherwise."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise FormatError(f"{path}: cannot read gripper spec ({exc.strerror or exc})") from exc
    try:
        if path.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            import yaml

            data = yaml.safe_load(text)
    except Exception as exc:
        raise FormatError(f"{path}: not valid {'JSON' if path.suffix.lower() == '.json' else 'YAML'}: {exc}") from exc
    if not isinstance(data, dict):
        raise FormatError(f"{path}: a gripper spec must be a mapping of keys ({', '.join(SPEC_KEYS[:10])})")
    return data


def load_gripper_spec(path: str | os.PathLike[str]) -> GripperModel:
    """The `GripperModel` a spec file describes (see the module docstring)."""
    path = Path(path)
    spec = read_spec_file(path)
    where = str(path)
    mjcf = spec.get("mjcf")
    if not isinstance(mjcf, str) or not mjcf:
        raise FormatError(f"{where}: field 'mjcf' must name the gripper's MJCF file")
    xml_path = (path.parent / mjcf) if not Path(mjcf).is_absolute() else Path(mjcf)
    try:
        xml = xml_path.read_text()
    except OSError as exc:
        raise FormatError(f"{where}: field 'mjcf': cannot read {xml_path} ({exc.strerror or exc})") from exc
    assets = collect_assets(xml, xml_path.parent, where)
    spec = dict(spec)
    spec.setdefault("name", xml_path.stem)
    return gripper_model_from_xml(xml, spec, assets=assets, where=where)


def collect_assets(xml: str, folder: Path, where: str = "gripper") -> dict[str, bytes]:
    """Files the MJCF refers to (`file="..."` attributes), keyed as MuJoCo looks them up."""
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise FormatError(f"{where}: the MJCF is not valid XML: {exc}") from exc
    comp = root.find("compiler")
    dirs = {"mesh": "", "texture": "", "hfield": "", "skin": ""}
    if comp is not None:
        asset_dir = comp.get("assetdir", "")
        for k in ("mesh", "hfield", "skin"):
            dirs[k] = comp.get("meshdir", asset_dir)
        dirs["texture"] = comp.get("texturedir", asset_dir)
    out: dict[str, bytes] = {}
    for el in root.iter():
        f = el.get("file")
        if not f or el.tag == "include":
            continue
        d = dirs.get(el.tag, "")
        p = folder / d / f
        try:
            data = p.read_bytes()
        except OSError as exc:
            raise FormatError(f"{where}: the MJCF's {el.tag} file {f!r} cannot be read at {p} ({exc.strerror or exc})") from exc
        out[f] = data
        if d:
            out[os.path.join(d, f)] = data
            out[d.rstrip("/") + "/" + f] = data
    return out


def _grasp_frame(value: Any, where: str) -> np.ndarray:
    """T_tcp_from_grasp from the spec's `grasp_frame` field."""
    if value is None:
        return np.eye(4)
    if not isinstance(value, Mapping):
        raise FormatError(f"{where}: field 'grasp_frame' must be a mapping (position, and axes, rotation or quat_wxyz)")
    unknown = set(value) - {"position", "axes", "rotation", "quat_wxyz"}
    if unknown:
        raise FormatError(f"{where}: field 'grasp_frame' has unknown keys {sorted(unknown)}")
    pos = np.asarray(value.get("position", [0, 0, 0]), np.float64)
    if pos.shape != (3,) or not np.all(np.isfinite(pos)):
        raise FormatError(f"{where}: grasp_frame.position must be three numbers (metres)")
    given = [k for k in ("axes", "rotation", "quat_wxyz") if k in value]
    if len(given) > 1:
        raise FormatError(f"{where}: grasp_frame takes one of axes, rotation, quat_wxyz, not {given}")
    R = np.eye(3)
    try:
        if "axes" in value:
            ax = value["axes"]
            if not isinstance(ax, Mapping) or set(ax) != {"approach", "closing"}:
                raise FormatError(f"{where}: grasp_frame.axes needs exactly 'approach' and 'closing' (e.g. z, -y)")
            R = T_theirs_from_ours(str(ax["approach"]), str(ax["closing"]))[:3, :3]
        elif "rotation" in value:
            R = np.asarray(value["rotation"], np.float64)
            if R.shape != (3, 3) or np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
                raise FormatError(f"{where}: grasp_frame.rotation must be a proper 3x3 rotation (columns: our x, y, z)")
        elif "quat_wxyz" in value:
            R = rotation_from_quat(value["quat_wxyz"])
    except ContractError as exc:
        raise FormatError(f"{where}: grasp_frame: {exc}") from exc
    return pose_from(R, pos)


def _number(spec: Mapping, key: str, where: str, required: bool = True) -> float | None:
    v = spec.get(key)
    if v is None:
        if required:
            raise FormatError(f"{where}: field {key!r} is required (a number)")
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
        raise FormatError(f"{where}: field {key!r} must be a number, got {v!r}")
    return float(v)


def gripper_model_from_xml(xml: str, spec: Mapping[str, Any], assets: Mapping[str, bytes] | None = None,
                           where: str = "gripper spec") -> GripperModel:
    """A `GripperModel` from MJCF text and the spec's keys (`mjcf` is ignored here)."""
    import mujoco

    unknown = set(spec) - set(SPEC_KEYS)
    if unknown:
        raise FormatError(f"{where}: unknown field(s) {sorted(unknown)}; known: {', '.join(SPEC_KEYS)}")
    assets = dict(assets or {})
    try:
        mspec = parse_gripper_xml(xml, assets, str(spec.get("name") or "gripper"))
        model = mspec.compile()
    except Exception as exc:
        raise FormatError(f"{where}: MuJoCo cannot load the gripper's MJCF: {exc}") from exc
    root_body = spec.get("root_body")
    if root_body is None:
        first = [b for b in range(1, model.nbody) if model.body_parentid[b] == 0]
        if not first:
            raise FormatError(f"{where}: the MJCF has no body under its worldbody")
        root_body = model.body(first[0]).name
        if not root_body:
            raise FormatError(f"{where}: the MJCF's root body has no name; name it or give 'root_body'")
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, str(root_body)) < 0:
        raise FormatError(f"{where}: field 'root_body': no body named {root_body!r} in the MJCF")
    root = model.body(str(root_body)).id
    if model.body_parentid[root] != 0:
        raise FormatError(f"{where}: field 'root_body': {root_body!r} must be a child of the worldbody")
    if model.body_jntnum[root] > 0:
        raise FormatError(f"{where}: field 'root_body': {root_body!r} must have no joint (the validator mounts it)")
    actuator = spec.get("actuator")
    if not isinstance(actuator, str) or mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, actuator) < 0:
        names = [model.actuator(i).name for i in range(model.nu)]
        raise FormatError(f"{where}: field 'actuator' must name one of the MJCF's actuators {names}, got {actuator!r}")
    ctrl_open = _number(spec, "ctrl_open", where)
    ctrl_close = _number(spec, "ctrl_close", where)
    if ctrl_open == ctrl_close:
        raise FormatError(f"{where}: ctrl_open and ctrl_close must differ")
    pads = resolve_pads(spec.get("pads"), mspec, model, where)
    tcp = spec.get("tcp")
    if not isinstance(tcp, Mapping) or len(tcp) != 1 or next(iter(tcp)) not in ("site", "body"):
        raise FormatError(f"{where}: field 'tcp' must be {{site: NAME}} or {{body: NAME}}")
    kind, name = next(iter(tcp.items()))
    obj = mujoco.mjtObj.mjOBJ_SITE if kind == "site" else mujoco.mjtObj.mjOBJ_BODY
    tid = mujoco.mj_name2id(model, obj, str(name))
    if tid < 0:
        raise FormatError(f"{where}: field 'tcp': no {kind} named {name!r} in the MJCF")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    tcp_body = model.site_bodyid[tid] if kind == "site" else tid
    b = tcp_body
    while b > 0 and b != root:
        if model.body_jntnum[b] > 0:
            raise FormatError(f"{where}: field 'tcp': {kind} {name!r} moves with a joint; put the TCP on the gripper's base")
        b = model.body_parentid[b]
    if b != root:
        raise FormatError(f"{where}: field 'tcp': {kind} {name!r} is not part of the root body {root_body!r}")
    if kind == "site":
        T_world_tcp = pose_from(data.site_xmat[tid].reshape(3, 3), data.site_xpos[tid])
    else:
        T_world_tcp = pose_from(data.xmat[tid].reshape(3, 3), data.xpos[tid])
    T_world_root = pose_from(data.xmat[root].reshape(3, 3), data.xpos[root])
    T_tcp_grasp = _grasp_frame(spec.get("grasp_frame"), where)
    T_root_grasp = invert(T_world_root) @ T_world_tcp @ T_tcp_grasp
    force = _number(spec, "force_limit", where, required=False)
    friction = _number(spec, "pad_friction", where, required=False)
    if force is not None and force <= 0:
        raise FormatError(f"{where}: field 'force_limit' must be > 0 N")
    if friction is not None and friction < 0:
        raise FormatError(f"{where}: field 'pad_friction' must be >= 0")
    squeeze = _number(spec, "squeeze_force", where, required=False)
    if squeeze is not None and (squeeze <= 0 or force is not None):
        raise FormatError(f"{where}: field 'squeeze_force' must be > 0 N and cannot be given with 'force_limit'")
    out = GripperModel(name=str(spec.get("name") or "mjcf_gripper"), xml=xml, root_body=str(root_body),
                       actuator=actuator, ctrl_open=ctrl_open, ctrl_close=ctrl_close, pad_geoms=tuple(pads),
                       T_root_from_grasp=T_root_grasp, assets=tuple(sorted(assets.items())), force_limit=force,
                       pad_friction=friction)
    if squeeze is not None:
        out = calibrate_squeeze(out, squeeze, where)
    return out


def resolve_pads(value: Any, mspec, model, where: str) -> tuple[str, ...]:
    """Geom names of the spec's `pads` (a list of geom names, or {geoms, bodies, classes})."""
    import mujoco

    if isinstance(value, (list, tuple)):
        value = {"geoms": list(value)}
    if not isinstance(value, Mapping) or not value or set(value) - {"geoms", "bodies", "classes"}:
        raise FormatError(f"{where}: field 'pads' must list geom names or map geoms / bodies / classes to name lists")
    for k, v in value.items():
        if not isinstance(v, (list, tuple)) or not all(isinstance(p, str) for p in v):
            raise FormatError(f"{where}: field 'pads.{k}' must be a list of names")
    collide = [g for g in mspec.geoms if int(g.contype) or int(g.conaffinity)]
    out: list[str] = []
    for p in value.get("geoms", ()):
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, p) < 0:
            raise FormatError(f"{where}: field 'pads': no geom named {p!r} in the MJCF")
        out.append(p)
    for b in value.get("bodies", ()):
        if mspec.body(b) is None:
            raise FormatError(f"{where}: field 'pads.bodies': no body named {b!r} in the MJCF")
        mine = [g.name for g in collide if g.parent.name == b]
        if not mine:
            raise FormatError(f"{where}: field 'pads.bodies': body {b!r} has no collision geom")
        out.extend(mine)
    for c in value.get("classes", ()):
        mine = [g.name for g in collide if g.classname.name == c]
        if not mine:
            known = sorted({g.classname.name for g in mspec.geoms})
            raise FormatError(f"{where}: field 'pads.classes': no collision geom of class {c!r} (classes: {known})")
        out.extend(mine)
    out = list(dict.fromkeys(out))
    if len(out) < 2:
        raise FormatError(f"{where}: field 'pads' must give at least two geoms (one per finger), got {out}")
    return tuple(out)


def calibrate_squeeze(gripper: GripperModel, squeeze: float, where: str = "gripper spec",
                      saturate: float = 0.2) -> GripperModel:
    """`gripper` with its grip actuator set to squeeze with `squeeze` N per finger.

    A position servo is made stiff (it reaches its force limit `saturate` x its stroke before its target;
    stiffer would ring at the 2 ms step: the fingers are light) and force-limited (the trial ramps its
    control, so the stiff servo does not slam the fingers shut); the limit is found by measuring the pad force on a probe block
    (`gripper.measure_squeeze`) and scaling it linearly (a tendon, gear or linkage between actuator and
    pads), then measured again: ContractError-free only if it lands within 10 %.
    """
    from dataclasses import replace

    geo = measure_gripper(gripper)
    span = abs(geo.actuator_length[0] - geo.actuator_length[1])
    if not span > 0:
        raise FormatError(f"{where}: the grip actuator's length does not change between open and closed")
    act = parse_gripper_xml(gripper.xml, dict(gripper.assets), gripper.name).actuator(gripper.actuator)
    servo = float(act.biasprm[1]) < 0  # a position servo (else a force motor: the limit alone sets the force)
    limit = squeeze
    for _ in range(3):
        trial = replace(gripper, force_limit=limit, servo_kp=limit / (saturate * span) if servo else None,
                        squeeze_force=squeeze)
        got = measure_gripper(trial).squeeze
        if not got > 0:
            raise FormatError(f"{where}: field 'squeeze_force': the pads press on nothing when closed on a probe block")
        if abs(got - squeeze) <= 0.02 * squeeze:
            break
        limit *= squeeze / got
    if abs(got - squeeze) > 0.1 * squeeze:
        raise FormatError(f"{where}: field 'squeeze_force': {squeeze:g} N asked, {got:.1f} N measured")
    return trial
