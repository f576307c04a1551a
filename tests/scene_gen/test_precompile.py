"""`python -m scene_gen.precompile` (run by `make setup`) compiles every kernel of the default pipeline."""

from __future__ import annotations

from scene_gen.fusion import density, recolor
from scene_gen.precompile import precompile
from scene_gen.sensor import kernels, lit_kernels


def test_precompile_leaves_every_default_path_kernel_compiled():
    precompile()
    compiled = {f.__name__: bool(f.signatures) for f in (
        lit_kernels.shade_lit, lit_kernels.shadow_rays, lit_kernels.mark_shadowed, kernels.build_rays,
        kernels.shade_hits, recolor._recolor_view, density._nearest_per_run)}
    assert all(compiled.values()), compiled
