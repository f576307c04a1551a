import numpy as np
import pytest

from loaders.label_maps import builtin_map, get_label_map, load_remap
from toolkit.errors import ConfigError
from toolkit.taxonomy import SCANNET_TRAIN_IDS, tabletop_class, tabletop_ids


def test_builtin_maps_and_background_handling():
    m52, m53, m72, m73 = (get_label_map(n) for n in ("toscene52", "toscene53", "toscene72", "toscene73"))
    assert (m52.num_classes, m53.num_classes, m72.num_classes, m73.num_classes) == (52, 53, 72, 73)
    tab = np.array(tabletop_ids())
    assert m52.encode(tab).tolist() == list(range(52)) and m53.encode(tab).tolist() == list(range(52))
    assert m72.encode(tab).tolist() == list(range(20, 72))
    assert m72.encode(np.array(SCANNET_TRAIN_IDS)).tolist() == list(range(20))
    # NYU40 background and 0: ignored in 52/53; only the 20 ScanNet classes survive in 72/73.
    assert set(m52.ignored_ids()) == set(range(41)) and 52 not in m53.encode(np.arange(94))
    assert set(m73.ignored_ids()) == ({0} | set(range(1, 41))) - set(SCANNET_TRAIN_IDS)
    assert m52.encode(np.array([7, 2, 0, 255, -1, 1000])).tolist() == [-1] * 6
    m255 = builtin_map("toscene52", ignore_index=255)
    assert m255.encode(np.array([7, 57])).tolist() == [255, tabletop_class("mug").train_index]
    bg = get_label_map("toscene52+background")
    assert bg.num_classes == 53 and bg.class_names[-1] == "background"
    assert bg.encode(np.array([7, 2, 0, 57])).tolist() == [52, 52, -1, 16]
    assert m72.decode(m72.encode(np.array([7, 57, 3]))).tolist() == [7, 57, 3]
    assert m53.decode(np.array([52, -1])).tolist() == [0, 0]


def test_yaml_remap(tmp_path):
    p = tmp_path / "coarse.yaml"
    p.write_text("name: coarse\ndefault: 2\nmap:\n  mug: 0\n  Remote Control: 1\n  42: 1\n  table: ignore\n  nyu40:lamp: ignore\n")
    m = load_remap(p)
    assert m.name == "coarse" and m.num_classes == 3
    assert m.encode(np.array([57, 59, 42, 7, 35, 45, 2])).tolist() == [0, 1, 1, -1, -1, 2, 2]
    assert m.class_names[0] == "mug"


def test_csv_remap(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("source,target\n# mugs\nmug,0\n43,1\nfloor,ignore\n")
    m = get_label_map(p, ignore_index=255)
    assert m.encode(np.array([57, 43, 2, 45])).tolist() == [0, 1, 255, 255]


@pytest.mark.parametrize(
    "text, message",
    [
        ("map: {mugg: 0}", "unknown class name 'mugg'"),
        ("map: {lamp: 0}", "ambiguous; write tabletop:lamp"),
        ("map: {91: 0}", "raw id 91 is outside the taxonomy"),
        ("map: {mug: -3}", "must be an index >= 0"),
        ("map: {mug: 0, 57: 1}", "mapped twice"),
        ("map: {mug: 0}\nnum_classes: 0", "'num_classes'"),
        ("map: {mug: 1}\nclass_names: [a]", "'class_names' must be a list of 2"),
        ("mapp: {mug: 0}", "'map' entry"),
        ("map: {mug: 0}\ncolour: 1", "unknown key"),
        ("map: [", "not valid YAML"),
        ("map: {mug: ignore}", "every id to ignore"),
    ],
)
def test_bad_remaps_name_file_and_entry(tmp_path, text, message):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=message) as info:
        load_remap(p)
    assert str(p) in str(info.value)


def test_bad_csv_and_unknown_map(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("src,dst\nmug,0\n")
    with pytest.raises(ConfigError, match="header 'source,target'"):
        load_remap(p)
    p.write_text("source,target\nmug,0,1\n")
    with pytest.raises(ConfigError, match="row 2 has 3 fields"):
        load_remap(p)
    with pytest.raises(ConfigError, match="unknown label map 'toscene99'"):
        get_label_map("toscene99")
