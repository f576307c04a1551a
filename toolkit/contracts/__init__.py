"""Stage contracts: typed, frozen, validated dataclasses with versioned save/load."""

from toolkit.contracts.codec import load, save, to_state
from toolkit.contracts.types import (
    Camera,
    CameraIntrinsics,
    ConvexPart,
    LabelledCloud,
    Light,
    Material,
    MeshAsset,
    RenderedView,
    Scene,
    SceneElement,
    Texture,
)

__all__ = [
    "Camera",
    "CameraIntrinsics",
    "ConvexPart",
    "LabelledCloud",
    "Light",
    "Material",
    "MeshAsset",
    "RenderedView",
    "Scene",
    "SceneElement",
    "Texture",
    "load",
    "save",
    "to_state",
]
