"""Synthetic tabletop scenes: assets, scene composition, sensor simulation, fusion, dataset runs."""

import os as _os

# numba (sensor kernels, fusion's density and recolouring) tries TBB first and warns when it finds
# Open3D's older TBB; its own work queue needs no library. Set before any numba import, for every module
# of the package and the worker processes it starts; a user's own NUMBA_THREADING_LAYER wins.
_os.environ.setdefault("NUMBA_THREADING_LAYER", "workqueue")
