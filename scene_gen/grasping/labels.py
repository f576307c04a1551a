"""Dense per-scene grasp labels (issue 19): candidates on every object, each tried in the settled clutter.

`label_scene(scene, cloud, settings, seed)` samples candidate grasps per object from two sources:
    mesh   points sampled (seeded, area-weighted) on the object's true posed mesh, planned by
           `scene_gen.grasping.planner.plan_object` (primitive fits + antipodal pairs) with every other
           fused point of the scene as obstacles;
    cloud  the object's own fused points, planned the same way (what a robot would see).
Both check each candidate against the points with the gripper's measured finger/pad/palm boxes
(`GripperGeometry`, the real finger geometry as MuJoCo measures it). Candidates of the two sources
are interleaved best first; an object with fewer than `min_per_object` surviving candidates is topped
up with seeded jittered copies of its own candidates (source "jitter") or, without any, top-down
grasps over its mesh centre (source "fallback", width = the gripper's opening): these are meant to give failures as well as successes.
Every candidate is then tried with MuJoCo (`scene_gen.grasping.validate`) in the scene's settled world
(`scene_gen.grasping.scene_model.scene_world`, the same world `tabletop grasp validate --scene` builds).

Poses are rounded to float32 before they are tried, so a replay of the stored (float32) poses with
`tabletop grasp validate --scene DIR/idN --grasps grasps.npz` runs exactly the same trials.

Files (`write_scene_grasps`), in the scene's sidecar folder:
    grasps.npz  pose (G, 4, 4) float32 T_world_from_grasp (grasp frame: TCP between the pads, +z approach,
                +x closing; `scene_gen.grasping.frames`), width (G,) float32 m (object width between the
                pads at planning), instance (G,) int32, class_id (G,) int32, success (G,) bool, reason (G,)
                int8 index into reason_names, source (G,) int8 index into source_names, score (G,) float32,
                contact_indices (C,) int64 / contact_offsets (G + 1,) int64: the cloud points between the
                open pads at the grasp pose (grasp k: contact_indices[offsets[k]:offsets[k + 1]], indices into
                the scene's TO-Scene cloud), gripper (str), gripper_hash (str, sha256 of its model),
                trial_seed (int64), trial (str: the TrialSettings as JSON), format / version.
    grasps.csv  VGN-style: scene_id, qx, qy, qz, qw, x, y, z, width, label (1 success, 0 failure). Frame:
                world metres; the quaternion is VGN's grasp frame (+z approach, fingers close along +y), i.e.
                ours turned -90 degrees about z.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from loaders.grasps_npz import GRASPS_FORMAT, read_grasps_npz
from toolkit.errors import ConfigError
from toolkit.io import write_npz_atomic, write_text_atomic
from toolkit.seeding import derive_seed, make_rng

GRASPS_VERSION = 1
GRASPS_NPZ = "grasps.npz"
GRASPS_CSV = "grasps.csv"
#: Candidate sources, as indexed by grasps.npz's `source`.
LABEL_SOURCES = ("mesh", "cloud", "jitter", "fallback")
CSV_COLUMNS = ("scene_id", "qx", "qy", "qz", "qw", "x", "y", "z", "width", "label")


#: Trial protocols of the labels (`grasps.protocol`).
PROTOCOLS = ("label", "full")


def _check_protocol(protocol: str) -> None:
    if protocol not in PROTOCOLS:
        raise ConfigError(f"grasps.protocol is {protocol!r}; expected one of {', '.join(PROTOCOLS)}")


def label_trial(protocol: str = "label"):
    """The `TrialSettings` the labels are tried with.

    "full": `TrialSettings()`, the validator's default protocol. "label" (the default): the same physics,
    gripper, approach and closing, observed for a shorter time after closing: a lift of 10 cm in 0.25 s
    (minimum jerk: peak acceleration 9.2 m/s^2, against 15 cm in 0.35 s and 7.1 m/s^2; the analytic check's
    load bound follows the protocol) and a 0.1 s hold instead of 0.2 s. That is 20 % less simulated time
    per trial, most of a scene's labelling cost; on 1,210 trials of 6 default scenes it gives the full
    protocol's outcome for 99.0 % of them (`benchmarks/bench_grasp_labels.py --agreement`; docs/grasping.md).
    Either way the protocol is stored in grasps.npz (`trial`), and a replay runs the stored one.
    """
    from scene_gen.grasping.trial import TrialSettings

    _check_protocol(protocol)
    return TrialSettings() if protocol == "full" else TrialSettings(lift_height=0.10, lift_time=0.25, hold_time=0.1)


@dataclass(frozen=True)
class LabelSettings:
    """How many grasps a scene gets and how they are sampled.

    Attributes:
        per_scene: at least this many grasps are tried per scene (spread evenly over its objects).
        min_per_object: and at least this many per object.
        mesh_points: points sampled on each object's true mesh.
        antipodal_samples: first contacts sampled per object and source by the planner.
        approach_angles: approach directions tried per antipodal pair (planner; 2: from above and from the side).
        jitter_position / jitter_angle: size (m, rad) of the seeded perturbations that top up objects.
        gripper: a gripper spec file (`scene_gen.grasping.mjcf_gripper`), "" = the parametric parallel jaw.
        protocol: "label" (the labelling protocol `label_trial("label")`: the validator's, observed for a
            shorter time) or "full" (exactly `tabletop grasp validate`'s default protocol).
    """

    per_scene: int = 200
    min_per_object: int = 5
    mesh_points: int = 3000
    antipodal_samples: int = 30
    approach_angles: int = 2
    jitter_position: float = 0.015
    jitter_angle: float = 0.35
    gripper: str = ""
    protocol: str = "label"

    def __post_init__(self) -> None:
        _check_protocol(self.protocol)
        if self.per_scene < 1 or self.min_per_object < 1 or self.mesh_points < 10 or self.antipodal_samples < 0:
            raise ConfigError("grasps: per_scene >= 1, min_per_object >= 1, mesh_points >= 10, antipodal_samples >= 0")


@dataclass(frozen=True, eq=False)
class SceneGrasps:
    """The tried grasps of one scene (arrays as in grasps.npz) and what made them.

    Attributes: see the module docstring for the arrays; `seconds` (plan, trials) are wall times (not written).
    """

    scene_id: str
    pose: np.ndarray
    width: np.ndarray
    instance: np.ndarray
    class_id: np.ndarray
    success: np.ndarray
    reason: np.ndarray
    source: np.ndarray
    score: np.ndarray
    contact_indices: np.ndarray
    contact_offsets: np.ndarray
    gripper: str
    gripper_hash: str
    trial_seed: int
    reason_names: tuple[str, ...]
    trial: str = "{}"
    seconds: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.pose)

    def arrays(self) -> dict[str, np.ndarray]:
        return {"format": np.array(GRASPS_FORMAT), "version": np.array(GRASPS_VERSION, np.int64),
                "pose": self.pose, "width": self.width, "instance": self.instance, "class_id": self.class_id,
                "success": self.success, "reason": self.reason, "reason_names": np.array(self.reason_names),
                "source": self.source, "source_names": np.array(LABEL_SOURCES), "score": self.score,
                "contact_indices": self.contact_indices, "contact_offsets": self.contact_offsets,
                "gripper": np.array(self.gripper), "gripper_hash": np.array(self.gripper_hash),
                "trial_seed": np.array(self.trial_seed, np.int64), "trial": np.array(self.trial)}

    def summary(self) -> dict:
        """JSON-able counts: total, successes, per reason, and per class name (tried, success, rate)."""
        from toolkit.taxonomy import class_name

        reasons = {name: int((self.reason == k).sum()) for k, name in enumerate(self.reason_names)}
        per_class: dict[str, dict] = {}
        for cid in sorted(set(self.class_id.tolist())):
            m = self.class_id == cid
            n, ok = int(m.sum()), int(self.success[m].sum())
            per_class[class_name(int(cid))] = {"tried": n, "success": ok}
        return {"tried": len(self), "success": int(self.success.sum()), "reasons": reasons, "per_class": per_class,
                "objects": len(set(self.instance.tolist())), "gripper": self.gripper}


# ---------------------------------------------------------------------------------------- gripper


def gripper_hash(model) -> str:
    """sha256 of everything in a GripperModel that shapes a trial (XML, assets, frames, limits)."""
    h = hashlib.sha256()
    for part in (model.name, model.xml, model.root_body, model.actuator, repr(model.ctrl_open), repr(model.ctrl_close),
                 ",".join(model.pad_geoms), repr(model.force_limit), repr(model.pad_friction),
                 repr(model.servo_kp), repr(model.squeeze_force)):
        h.update(part.encode())
        h.update(b"\0")
    h.update(np.asarray(model.T_root_from_grasp, np.float64).tobytes())
    for name, data in model.assets:
        h.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
    return h.hexdigest()


@lru_cache(maxsize=4)
def gripper_of(spec: str = ""):
    """(GripperModel, GripperGeometry) of a spec file, or of the default parametric gripper for ""."""
    from scene_gen.grasping.gripper import ParallelJawGripper, measure_gripper

    if spec:
        from scene_gen.grasping.mjcf_gripper import load_gripper_spec

        model = load_gripper_spec(spec)
    else:
        model = ParallelJawGripper().model()
    return model, measure_gripper(model)


# ---------------------------------------------------------------------------------------- sampling


def sample_surface(vertices: np.ndarray, faces: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) points on a triangle mesh, area-weighted, from `rng` (float64, the mesh's frame)."""
    v = np.asarray(vertices, np.float64)
    tri = v[np.asarray(faces, np.int64)]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    if not area.sum() > 0:
        return tri.reshape(-1, 3)[:n]
    k = rng.choice(len(tri), size=n, p=area / area.sum())
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    w = np.stack([1 - s, s * (1 - r2), s * r2], 1)
    return np.einsum("nj,njk->nk", w, tri[k])


def _voxel_first(points: np.ndarray, voxel: float) -> np.ndarray:
    """Sorted indices of the first point (in input order) of each occupied voxel (as planner.voxel_downsample)."""
    keys = np.floor(points / voxel).astype(np.int64)
    keys -= keys.min(axis=0)
    span = keys.max(axis=0) + 1
    flat = (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2]
    _, first = np.unique(flat, return_index=True)
    return np.sort(first)


def _jittered(pose: np.ndarray, rng: np.random.Generator, pos: float, ang: float) -> np.ndarray:
    from scene_gen.grasping.frames import rotation_about

    T = pose.copy()
    T[:3, 3] += rng.uniform(-pos, pos, 3)
    R = rotation_about(T[:3, 2], rng.uniform(-ang, ang))[:3, :3] @ \
        rotation_about(T[:3, 0], rng.uniform(-ang / 2, ang / 2))[:3, :3]
    T[:3, :3] = R @ T[:3, :3]
    return T


def _fallback(centre: np.ndarray, top: float, k: int, rng: np.random.Generator) -> list[np.ndarray]:
    from scene_gen.grasping.frames import grasp_pose

    out = []
    for _ in range(k):
        yaw = rng.uniform(0, np.pi)
        p = np.array([centre[0], centre[1], top - rng.uniform(0.01, 0.03)])
        out.append(grasp_pose(p, (0.0, 0.0, -1.0), (np.cos(yaw), np.sin(yaw), 0.0)))
    return out


def _as_float32(T: np.ndarray) -> np.ndarray:
    """The pose exactly as grasps.npz stores it (float32), back in float64: what is tried is what is stored."""
    return np.asarray(T, np.float32).astype(np.float64)


def between_pads(xyz: np.ndarray, tree, poses: np.ndarray, geometry) -> list[np.ndarray]:
    """Per pose, the sorted indices (int64) of the points inside the open pads' closing region.

    xyz: (N, 3) world points; poses: (G, 4, 4) T_world_from_grasp; the region is the box between the
    pads' inner faces (pad_x) over their common contact area (pad_y, pad_z), grasp frame.
    """
    from scene_gen.grasping.frames import invert

    lo = np.array([geometry.pad_x[0], geometry.pad_y[0], geometry.pad_z[0]])
    hi = np.array([geometry.pad_x[1], geometry.pad_y[1], geometry.pad_z[1]])
    radius = float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi))))
    out = []
    for T in poses:
        near = np.asarray(tree.query_ball_point(T[:3, 3], radius), np.int64)
        if len(near) == 0:
            out.append(near)
            continue
        Ti = invert(T)
        local = xyz[near] @ Ti[:3, :3].T + Ti[:3, 3]
        inside = np.all((local >= lo) & (local <= hi), axis=1)
        out.append(np.sort(near[inside]))
    return out


def _object_candidates(obj, mask: np.ndarray, xyz: np.ndarray, obstacles, geometry, planner, want: int,
                       settings: LabelSettings, seed: int, support: float) -> list[tuple[np.ndarray, int, float, float]]:
    """(pose, source index, width, score) for one object, interleaving mesh and cloud candidates best first.
    obstacles: (points (M, 3), their instance ids (M,)) of the whole cloud thinned to the obstacle voxel."""
    from scene_gen.grasping.planner import plan_object

    iid = obj.instance_id
    T = obj.T_world_from_object
    pts = sample_surface(obj.asset.vertices, obj.asset.faces, settings.mesh_points, make_rng(seed, "mesh_points", iid))
    pts = pts @ T[:3, :3].T + T[:3, 3]
    # only obstacles the gripper can reach while grasping this object (the planner's collision checks look
    # within geometry.radius + pregrasp + clearance of a candidate's TCP, which lies near the object)
    reach = geometry.radius + planner.pregrasp_distance + planner.clearance + 0.1
    lo, hi = pts.min(axis=0) - reach, pts.max(axis=0) + reach
    near = (obstacles[1] != iid) & np.all((obstacles[0] >= lo) & (obstacles[0] <= hi), axis=1)
    others = obstacles[0][near]
    lists = []
    for src, target in ((0, pts), (1, xyz[mask])):
        if len(target) < 10:
            lists.append([])
            continue
        plan = plan_object(target, others, geometry, planner, support_height=support, key=f"{src}:{iid}")
        lists.append([(c.pose, src, c.width, c.score) for c in plan.candidates])
    merged = []
    for k in range(max(len(lists[0]), len(lists[1]))):
        for lst in lists:
            if k < len(lst):
                merged.append(lst[k])
    merged = merged[:want]
    if len(merged) < want:
        rng = make_rng(seed, "top_up", iid)
        if merged:
            base = list(merged)
            while len(merged) < want:
                P, _, w, _ = base[len(merged) % len(base)]
                merged.append((_jittered(P, rng, settings.jitter_position, settings.jitter_angle), 2, w, 0.0))
        else:
            top = float(pts[:, 2].max())
            centre = pts.mean(axis=0)
            merged += [(P, 3, float(geometry.opening), 0.0) for P in _fallback(centre, top, want, rng)]
    return merged


def label_scene(scene, cloud, settings: LabelSettings = LabelSettings(), seed: int = 0, collision: str = "auto",
                cache=None, trial=None) -> SceneGrasps:
    """Sample, try and label the grasps of one scene (see the module docstring).

    Args:
        scene: the settled `toolkit.contracts.Scene`.  cloud: its `LabelledCloud` (the written TO-Scene cloud).
        seed: the scene's seed; sampling and trial streams derive from it.  collision: the scene's
            physics.collision setting (the world is built as `tabletop grasp validate --scene` builds it).
        trial: `TrialSettings` (None: `label_trial(settings.protocol)`).
    """
    from scipy.spatial import cKDTree

    from scene_gen.grasping.planner import PlannerSettings
    from scene_gen.grasping.scene_model import scene_world
    from scene_gen.grasping.trial import REASONS
    from scene_gen.grasping.validate import GraspTask, ValidationJob, validate_many

    t0 = time.perf_counter()
    model, geometry = gripper_of(settings.gripper)
    trial = trial or label_trial(settings.protocol)
    sw = scene_world(scene, collision, cache)
    xyz = np.asarray(cloud.xyz, np.float64)
    inst = np.asarray(cloud.instance, np.int64)
    objects = list(scene.objects)
    planner = PlannerSettings(antipodal_samples=settings.antipodal_samples, approach_angles=settings.approach_angles, seed=derive_seed(seed, "grasp_labels"),
                              max_candidates=max(settings.min_per_object, math.ceil(settings.per_scene / max(len(objects), 1))))
    want = planner.max_candidates
    rows = []  # (pose, source, width, score, instance, class_id, target)
    keep = _voxel_first(xyz, planner.obstacle_voxel)  # thinned once per scene (the planner thins again: a no-op)
    obstacles = (xyz[keep], inst[keep])
    for obj in objects:
        mask = inst == obj.instance_id
        for P, src, w, s in _object_candidates(obj, mask, xyz, obstacles, geometry, planner, want, settings, seed,
                                               scene.table_top_height):
            rows.append((_as_float32(P), src, w, s, obj.instance_id, obj.class_id, sw.world.index_of(obj.instance_id)))
    t1 = time.perf_counter()
    trial_seed = derive_seed(seed, "grasp_trials")
    tasks = tuple(GraspTask(index=i, pose=r[0], target=r[6], info={"instance": r[4]}) for i, r in enumerate(rows))
    report = validate_many([ValidationJob(world=sw.world, gripper=model, tasks=tasks, settings=trial, seed=trial_seed,
                                          geometry=geometry)], 1)[0]
    t2 = time.perf_counter()
    poses = np.stack([r[0] for r in rows]).astype(np.float32) if rows else np.zeros((0, 4, 4), np.float32)
    contacts = between_pads(xyz, cKDTree(xyz), poses.astype(np.float64), geometry) if rows else []
    lengths = np.array([len(c) for c in contacts], np.int64)
    code = {r: i for i, r in enumerate(REASONS)}
    return SceneGrasps(
        scene_id=scene.scene_id, pose=poses,
        width=np.array([r[2] for r in rows], np.float32), instance=np.array([r[4] for r in rows], np.int32),
        class_id=np.array([r[5] for r in rows], np.int32),
        success=np.array([res.success for res in report.results], bool),
        reason=np.array([code[res.reason] for res in report.results], np.int8),
        source=np.array([r[1] for r in rows], np.int8), score=np.array([r[3] for r in rows], np.float32),
        contact_indices=np.concatenate(contacts).astype(np.int64) if contacts else np.zeros(0, np.int64),
        contact_offsets=np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64),
        gripper=model.name, gripper_hash=gripper_hash(model), trial_seed=trial_seed, reason_names=tuple(REASONS),
        trial=trial_json(trial),
        seconds={"plan": t1 - t0, "trials": t2 - t1, "contacts": time.perf_counter() - t2})


def label_settings_of(cfg) -> LabelSettings:
    """LabelSettings from a GenerateConfig's `grasps` section."""
    g = cfg.grasps
    return LabelSettings(per_scene=g.per_scene, min_per_object=g.min_per_object, gripper=g.gripper, protocol=g.protocol)


def label_scene_for_run(scene, cloud, cfg, seed: int) -> SceneGrasps:
    """`label_scene` as `tabletop generate` calls it: settings from cfg.grasps, the run's collision setting."""
    return label_scene(scene, cloud, label_settings_of(cfg), seed, collision=cfg.physics.collision)


def trial_json(trial) -> str:
    """The trial settings as canonical JSON text (stored in grasps.npz's `trial`)."""
    import json

    from toolkit.config import config_to_dict

    return json.dumps(config_to_dict(trial), sort_keys=True)


# ---------------------------------------------------------------------------------------- files


def vgn_quaternion(R: np.ndarray) -> np.ndarray:
    """(4,) x, y, z, w (scipy / VGN order) of VGN's grasp rotation for our grasp rotation R (3, 3)."""
    from scene_gen.grasping.frames import quat_wxyz

    Rz = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # -90 degrees about z
    w, x, y, z = quat_wxyz(np.asarray(R, np.float64) @ Rz)
    return np.array([x, y, z, w])


def grasps_csv(grasps: SceneGrasps) -> str:
    """The VGN-style CSV text of a scene's grasps (columns CSV_COLUMNS)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for T, width, ok in zip(grasps.pose.astype(np.float64), grasps.width, grasps.success, strict=True):
        q = vgn_quaternion(T[:3, :3])
        w.writerow([grasps.scene_id, *(f"{v:.9g}" for v in q), *(f"{v:.9g}" for v in T[:3, 3]),
                    "" if not np.isfinite(width) else f"{float(width):.9g}", int(ok)])
    return buf.getvalue()


def write_scene_grasps(grasps: SceneGrasps, folder: str | Path) -> dict[str, Path]:
    """Write grasps.npz and grasps.csv into `folder` (atomically); returns {"grasps": npz, "grasps_csv": csv}."""
    folder = Path(folder)
    npz, text = folder / GRASPS_NPZ, folder / GRASPS_CSV
    write_npz_atomic(npz, grasps.arrays())
    write_text_atomic(text, grasps_csv(grasps))
    return {"grasps": npz, "grasps_csv": text}


def scalar(a: np.ndarray):
    """The one value of a stored scalar (npz writers may store a 0-d array as shape (1,))."""
    return np.asarray(a).reshape(-1)[0].item()


REQUIRED = ("pose", "instance", "success", "reason", "reason_names", "contact_indices", "contact_offsets",
            "gripper_hash")


def read_scene_grasps(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of a grasps.npz (`loaders.grasps_npz.read_grasps_npz`, with the fields a replay needs);
    FormatError naming the file and the field when one is missing or wrong."""
    return read_grasps_npz(path, required=REQUIRED)


__all__ = ["GRASPS_CSV", "GRASPS_NPZ", "LABEL_SOURCES", "PROTOCOLS", "LabelSettings", "label_trial", "SceneGrasps", "between_pads", "grasps_csv",
           "gripper_hash", "gripper_of", "label_scene", "label_scene_for_run", "label_settings_of", "read_scene_grasps", "sample_surface", "scalar", "trial_json", "vgn_quaternion",
           "write_scene_grasps"]
