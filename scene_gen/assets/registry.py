"""Procedural mesh generators for TO-Scene tabletop object classes.

Each generator builds one randomised instance of a class as a single
watertight :class:`trimesh.Trimesh` and is registered under its TO-Scene class
name, so that new classes (eventually all 52) can be added with
:func:`register_generator` without touching the callers.

Frame and unit conventions (shared by every generator):

* Units are metres; the frame is right-handed with **z up**.
* The object is in its canonical upright resting pose (a book lies flat,
  cups/bowls/plates stand on their base, the mug handle points towards +x,
  the file box's open top faces +z).
* After generation the mesh is translated so that its lowest point is at
  exactly ``z = 0`` and its axis-aligned bounding box is centred at
  ``x = y = 0``.
* The mesh is watertight, consistently wound with outward normals
  (positive volume), free of NaNs and of zero-area faces, and small
  (< 5,000 faces) because scenes ray-cast it many times.

Randomness comes only from the ``np.random.Generator`` passed in; the same
generator state yields a bit-identical mesh.  ``mean_size`` is the dataset's
mean axis-aligned box size ``(dx, dy, dz)`` for the class.  Every dimension is
sampled as ``mean * f`` with ``f ~ N(1, SIZE_SD)`` clipped to
``[SIZE_CLIP_LO, SIZE_CLIP_HI]``; rotationally symmetric objects use
``max(dx, dy)`` as the mean diameter.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

import numpy as np
import trimesh

GeneratorFn = Callable[[np.random.Generator, tuple[float, float, float]], trimesh.Trimesh]

#: Modules whose import registers generators (see scene_gen/assets/generators/).
GENERATOR_MODULES = ("scene_gen.assets.generators",)

_REGISTRY: dict[str, GeneratorFn] = {}


# --------------------------------------------------------------------------
# registry
# --------------------------------------------------------------------------


def register_generator(class_name: str) -> Callable[[GeneratorFn], GeneratorFn]:
    """Decorator registering ``fn`` as the generator of ``class_name``.

    Raises ``ValueError`` if the name is empty or already registered.
    """
    if not isinstance(class_name, str) or not class_name:
        raise ValueError(f"class_name must be a non-empty string, got {class_name!r}")

    def decorator(fn: GeneratorFn) -> GeneratorFn:
        if class_name in _REGISTRY:
            raise ValueError(f"a generator for class {class_name!r} is already registered")
        _REGISTRY[class_name] = fn
        return fn

    return decorator


def generator_names() -> tuple[str, ...]:
    """Sorted names of all classes that have a registered generator."""
    _ensure_loaded()
    return tuple(sorted(_REGISTRY))


def generate_mesh(
    class_name: str,
    rng: np.random.Generator,
    mean_size: tuple[float, float, float],
) -> trimesh.Trimesh:
    """Generate one random instance of ``class_name`` (see module docstring).

    Raises ``KeyError`` (listing the known names) for an unknown class and
    ``ValueError`` for a ``mean_size`` that is not three positive finite numbers.
    """
    _ensure_loaded()
    try:
        fn = _REGISTRY[class_name]
    except KeyError:
        raise KeyError(
            f"no procedural generator for class {class_name!r}; "
            f"known classes: {', '.join(generator_names())}"
        ) from None
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    size = np.asarray(mean_size, dtype=np.float64)
    if size.shape != (3,) or not np.all(np.isfinite(size)) or np.any(size <= 0):
        raise ValueError(f"mean_size must be three positive finite numbers, got {mean_size!r}")
    return fn(rng, (float(size[0]), float(size[1]), float(size[2])))



_loaded = False


def _ensure_loaded() -> None:
    global _loaded
    if not _loaded:
        _loaded = True
        for module in GENERATOR_MODULES:
            importlib.import_module(module)
