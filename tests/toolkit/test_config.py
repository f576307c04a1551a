from dataclasses import dataclass, field

import pytest

from scene_gen.dataset.config import GenerateConfig, resolve_generate_config
from toolkit.config import (
    config_from_dict,
    config_to_dict,
    in_range,
    load_config,
    merge_overrides,
    ordered_pair,
)
from toolkit.errors import ConfigError


@dataclass(frozen=True)
class Inner:
    size: float = field(default=1.0, metadata=in_range(0.0, 2.0))
    span: tuple[float, float] = field(default=(0.1, 0.2), metadata=ordered_pair(0.0, 1.0))
    name: str = "a"


@dataclass(frozen=True)
class Outer:
    inner: Inner = Inner()
    count: int = 3
    flag: bool = False


def test_defaults_and_nested_values():
    cfg = config_from_dict(Outer, {"inner": {"size": 2, "span": [0.3, 0.4]}, "count": 5})
    assert cfg == Outer(inner=Inner(size=2.0, span=(0.3, 0.4)), count=5)
    assert isinstance(cfg.inner.size, float) and isinstance(cfg.inner.span, tuple)


def test_round_trip_through_dict():
    cfg = config_from_dict(Outer, {"inner": {"name": "b"}, "flag": True})
    assert config_from_dict(Outer, config_to_dict(cfg)) == cfg


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        ({"inner": {"sise": 1.0}}, "unknown key inner.sise (did you mean inner.size?)"),
        ({"cont": 1}, "unknown key cont"),
        ({"inner": {"size": -1.0}}, "inner.size = -1.0 is invalid"),
        ({"inner": {"span": [0.5, 0.4]}}, "inner.span"),
        ({"count": 1.5}, "count = 1.5 is invalid: expected int"),
        ({"flag": "yes"}, "flag = 'yes' is invalid: expected bool"),
        ({"inner": 3}, "inner must be a mapping"),
        ({"inner": {"size": float("nan")}}, "inner.size"),
    ],
)
def test_bad_values_name_the_key(data, fragment):
    with pytest.raises(ConfigError) as err:
        config_from_dict(Outer, data)
    assert fragment in str(err.value)


def test_dotted_overrides_parse_yaml_values():
    merged = merge_overrides({"inner": {"size": 1.0}}, ["inner.span=[0.2, 0.9]", "count=7", "flag=true"])
    assert merged == {"inner": {"size": 1.0, "span": [0.2, 0.9]}, "count": 7, "flag": True}
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        merge_overrides({}, ["count"])
    with pytest.raises(ConfigError, match="is a value, not a section"):
        merge_overrides({"count": 1}, ["count.x=1"])


def test_exponent_floats_without_a_dot_are_floats_in_files_and_overrides(tmp_path):
    """`1e-4` is a float as in YAML 1.2 (PyYAML's YAML 1.1 reads it as a string, so `optim.lr=1e-4`
    was refused as "expected float"); ints, words and dotted floats read as before."""
    merged = merge_overrides({}, ["inner.size=1e-1", "count=12", "inner.name=1e4x"])
    assert merged == {"inner": {"size": 0.1, "name": "1e4x"}, "count": 12} and isinstance(merged["count"], int)
    path = tmp_path / "c.yaml"
    path.write_text("inner:\n  size: 15E-1\n  span: [1e-2, .5]\n")
    cfg = load_config(Outer, path=path)
    assert cfg.inner == Inner(size=1.5, span=(0.01, 0.5)) and isinstance(cfg.inner.size, float)
    with pytest.raises(ConfigError, match=r"inner\.name = 2000\.0 is invalid: expected str"):
        load_config(Outer, path=path, overrides=["inner.name=2e3"])  # a number, as `inner.name=12` is


def test_yaml_file_then_overrides(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("inner:\n  size: 0.5\ncount: 2\n")
    cfg = load_config(Outer, path=path, overrides=["count=9"])
    assert cfg.inner.size == 0.5 and cfg.count == 9
    path.write_text("inner:\n  size: 0.5\n  bogus: 1\n")
    with pytest.raises(ConfigError, match=r"unknown key inner\.bogus.*c\.yaml"):
        load_config(Outer, path=path)
    path.write_text("- a list\n")
    with pytest.raises(ConfigError, match="mapping at the top level"):
        load_config(Outer, path=path)


def test_generate_config_checks():
    cfg = resolve_generate_config("vanilla", None, ("fusion.voxel_size=0.005",))
    assert isinstance(cfg, GenerateConfig) and cfg.fusion.voxel_size == 0.005
    with pytest.raises(ConfigError, match="fusion.voxel_size = -0.004 is invalid"):
        resolve_generate_config("vanilla", None, ("fusion.voxel_size=-0.004",))
    with pytest.raises(ConfigError, match="umbrella not offered by the sources; they offer procedural: alarm"):
        resolve_generate_config("vanilla", None, ("scene.classes=[mug, umbrella]",))
    with pytest.raises(ConfigError, match="unknown preset 'nope'"):
        resolve_generate_config("nope")
