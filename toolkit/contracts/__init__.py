"""Stage contracts: typed, frozen, validated dataclasses with versioned save/load."""

from toolkit.contracts.codec import load, save, to_state
from toolkit.contracts.types import (
    Camera,
    CameraIntrinsics,
    LabelledCloud,
    MeshAsset,
    RenderedView,
    Scene,
    SceneElement,
)

__all__ = [
    "Camera",
    "CameraIntrinsics",
    "LabelledCloud",
    "MeshAsset",
    "RenderedView",
    "Scene",
    "SceneElement",
    "load",
    "save",
    "to_state",
]
