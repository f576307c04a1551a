"""The TO-Scene format: writer, reader with validation, split lists and dataset layout."""

from loaders.toscene.layout import (
    SPLITS,
    VARIANTS,
    TosceneDataset,
    discover,
    read_split_lines,
    read_split_list,
    split_candidates,
)
from loaders.toscene.reader import (
    LABELLED_KEYS,
    MAX_POINTS,
    ExtraKeyWarning,
    FormatWarning,
    SceneFormatError,
    TosceneScene,
    read_scene,
    validate_arrays,
)
from loaders.toscene.writer import (
    TOSCENE_KEYS,
    bboxes_from_labels,
    split_line,
    toscene_arrays,
    variant_folder,
    write_class_means,
    write_scene_file,
    write_split_list,
)

__all__ = [
    "LABELLED_KEYS",
    "MAX_POINTS",
    "SPLITS",
    "TOSCENE_KEYS",
    "VARIANTS",
    "ExtraKeyWarning",
    "FormatWarning",
    "SceneFormatError",
    "TosceneDataset",
    "TosceneScene",
    "bboxes_from_labels",
    "discover",
    "read_scene",
    "read_split_lines",
    "read_split_list",
    "split_candidates",
    "split_line",
    "toscene_arrays",
    "validate_arrays",
    "variant_folder",
    "write_class_means",
    "write_scene_file",
    "write_split_list",
]
