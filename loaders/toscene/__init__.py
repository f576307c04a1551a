"""The TO-Scene format: writer (and, later, reader and validation)."""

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
    "TOSCENE_KEYS",
    "bboxes_from_labels",
    "split_line",
    "toscene_arrays",
    "variant_folder",
    "write_class_means",
    "write_scene_file",
    "write_split_list",
]
