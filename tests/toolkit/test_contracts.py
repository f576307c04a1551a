import numpy as np
import pytest

from scene_gen.scenes.compose import compose_scene
from scene_gen.sensor.trajectory import look_at
from toolkit.contracts import (
    Camera,
    CameraIntrinsics,
    LabelledCloud,
    MeshAsset,
    RenderedView,
    Scene,
    SceneElement,
    load,
    save,
    to_state,
)
from toolkit.errors import ContractError, FormatError


def _tri_asset(**kw):
    args = dict(name="t", class_id=57, vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0]], faces=[[0, 1, 2]],
                vertex_colors=[[1, 2, 3]] * 3)
    args.update(kw)
    return MeshAsset(**args)


def _states_equal(a, b) -> bool:
    ta, aa = to_state(a)
    tb, ab = to_state(b)
    return ta == tb and aa.keys() == ab.keys() and all(
        aa[k].dtype == ab[k].dtype and np.array_equal(aa[k], ab[k]) for k in aa
    )


def test_arrays_are_coerced_and_read_only():
    a = _tri_asset()
    assert a.vertices.dtype == np.float64 and a.faces.dtype == np.int32 and a.vertex_colors.dtype == np.uint8
    with pytest.raises(ValueError):
        a.vertices[0, 0] = 5.0
    with pytest.raises(AttributeError):
        a.name = "x"


@pytest.mark.parametrize(
    ("kw", "fragment"),
    [
        ({"vertices": [[0, 0], [1, 0], [0, 1]]}, "vertices: expected shape (N, 3)"),
        ({"faces": [[0, 1, 3]]}, "faces: index outside 0..2"),
        ({"vertices": [[0, 0, np.nan], [1, 0, 0], [0, 1, 0]]}, "vertices: contains NaN"),
        ({"class_id": 91}, "class_id: 91 is not"),
        ({"vertex_colors": [[1, 2, 300]] * 3}, "do not fit uint8"),
        ({"faces": [[0.5, 1, 2]]}, "non-integral"),
    ],
)
def test_invalid_assets_name_the_field(kw, fragment):
    with pytest.raises(ContractError) as err:
        _tri_asset(**kw)
    assert fragment in str(err.value)


def test_pose_must_be_rigid():
    bad = np.eye(4)
    bad[0, 0] = 2.0
    with pytest.raises(ContractError, match="not a proper rotation"):
        SceneElement(instance_id=1, asset=_tri_asset(), T_world_from_object=bad)
    mirror = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(ContractError, match="proper rotation"):
        SceneElement(instance_id=1, asset=_tri_asset(), T_world_from_object=mirror)


def test_scene_rejects_duplicate_instances_and_bad_background():
    e1 = SceneElement(1, _tri_asset(), np.eye(4))
    with pytest.raises(ContractError, match="unique"):
        Scene("s", 0, (e1, SceneElement(1, _tri_asset(), np.eye(4))), (), 0.7, (1.0, 1.0))
    with pytest.raises(ContractError, match="instance 0"):
        Scene("s", 0, (), (e1,), 0.7, (1.0, 1.0))


def test_camera_inverse_pose():
    T = look_at(np.array([1.0, -0.5, 1.2]), np.array([0.0, 0.1, 0.7]))
    cam = Camera("v", CameraIntrinsics.from_fov(64, 48, 87.0), T)
    assert np.allclose(cam.T_camera_from_world @ cam.T_world_from_camera, np.eye(4), atol=1e-12)


def test_scene_save_load_round_trip(tmp_path, small_cfg):
    scene = compose_scene("id3", 1234, small_cfg.scene).scene
    path = save(scene, tmp_path / "scene.npz")
    back = load(Scene, path)
    assert _states_equal(scene, back)
    # byte-deterministic: saving the loaded copy gives the same bytes
    assert save(back, tmp_path / "again.npz").read_bytes() == path.read_bytes()


def test_view_and_cloud_round_trip(tmp_path):
    k = CameraIntrinsics(8, 6, 10.0, 11.0, 3.5, 2.5)
    cam = Camera("v0", k, np.eye(4))
    rng = np.random.default_rng(0)
    view = RenderedView(cam, rng.integers(0, 255, (6, 8, 3)), rng.uniform(0, 2, (6, 8)), rng.integers(-1, 4, (6, 8)),
                        rng.integers(-1, 60, (6, 8)), rng.normal(size=(6, 8, 3)))
    assert _states_equal(view, load(RenderedView, save(view, tmp_path / "v.npz")))
    cloud = LabelledCloud(rng.normal(size=(5, 3)), rng.integers(0, 255, (5, 3)), rng.normal(size=(5, 3)),
                          [57, 7, -1, 2, 57], [1, 0, -1, 0, 1])
    assert _states_equal(cloud, load(LabelledCloud, save(cloud, tmp_path / "c.npz")))


def test_load_refuses_wrong_schema_and_newer_version(tmp_path):
    cloud = LabelledCloud(np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)), [7], [0])
    path = save(cloud, tmp_path / "c.npz")
    with pytest.raises(FormatError, match="expected 'tabletop.scene'"):
        load(Scene, path)

    class Older(LabelledCloud):
        VERSION = 0

    with pytest.raises(FormatError, match="newer than this toolkit reads"):
        load(Older, path)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(FormatError, match="junk.npz"):
        load(Scene, tmp_path / "junk.npz")
