"""ptzcal: calibrate pan-tilt-zoom cameras.

Public API (radians inside; names ending in ``_deg`` are degrees)::

    ptzcal.estimate(world, image)      # 3x4 camera matrix (DLT, refined to the ML estimate)
    ptzcal.decompose(M)                # intrinsics, R, T, camera centre, orientation
    ptzcal.Intrinsics(fx, fy, ox, oy)  # pinhole intrinsics
    ptzcal.load_intrinsics(path)       # any camera file ptzcal reads
    ptzcal.register(obs, camera)       # the mount from surveyed points; then locate, aim_at_world, footprint, follow

Names are imported lazily, so ``import ptzcal`` stays cheap.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

# public name -> "module:attribute" (relative to ptzcal). A new public function is one line here.
_LAZY = {
    "Intrinsics": "geometry.camera:Intrinsics",
    "load_intrinsics": "io.camera_files:load_intrinsics",
    "load_model": "io.camera_files:load_model",
    "PTZModel": "model:PTZModel",
    "PtzcalError": "errors:PtzcalError",
    "InputError": "errors:InputError",
    "DegenerateDataError": "errors:DegenerateDataError",
    "EstimationError": "errors:EstimationError",
    "estimate": "geometry.dlt:estimate",
    "decompose": "geometry.decompose:decompose",
    "estimate_rotation": "features:estimate_rotation",
    "calibrate_images": "chessboard:calibrate_images",
    "aim": "geometry.aim:aim",
    "predict": "geometry.aim:predict",
    "slew_time": "geometry.kinematics:slew_time",
    "register": "world:register",
    "locate": "world:locate",
    "footprint": "world:footprint_of",
    "aim_at_world": "world:aim_at_world",
    "follow": "world:follow_track",
    "Mount": "geometry.world:Mount",
    "fit_mount": "geometry.mount_fit:fit_mount",
    "project_world": "geometry.world:project",
    "track": "tracking:track",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        mod, attr = _LAZY[name].split(":")
        value = getattr(importlib.import_module(f"{__name__}.{mod}"), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ptzcal' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
