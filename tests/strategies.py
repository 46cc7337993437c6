"""Hypothesis strategies for cameras and poses (radians inside)."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from ptzcal.geometry.camera import Intrinsics


@st.composite
def intrinsics(draw, skew: bool = False, square: bool = False):
    """Plausible pinhole intrinsics: f 300..5000 px, principal point near the centre of a 640..4000 image."""
    w = draw(st.integers(640, 4000))
    h = draw(st.integers(480, 3000))
    fx = draw(st.floats(300, 5000))
    fy = fx if square else fx * draw(st.floats(0.9, 1.1))
    ox = (w - 1) / 2 + draw(st.floats(-0.05, 0.05)) * w
    oy = (h - 1) / 2 + draw(st.floats(-0.05, 0.05)) * h
    s = draw(st.floats(-0.02, 0.02)) * fx if skew else 0.0
    return Intrinsics(fx=fx, fy=fy, ox=ox, oy=oy, skew=s, image_width=w, image_height=h)


def angles_deg(lo: float, hi: float):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def pan_tilt(draw, max_tilt_deg: float = 80.0):
    """A head pose (pan, tilt) in radians: pan across +-180, tilt within +-max_tilt_deg."""
    pan = np.radians(draw(angles_deg(-180, 180)))
    tilt = np.radians(draw(angles_deg(-max_tilt_deg, max_tilt_deg)))
    return float(pan), float(tilt)


@st.composite
def rotations(draw):
    """A uniformly spread rotation matrix from a random unit quaternion."""
    q = np.array([draw(st.floats(-1, 1)) for _ in range(4)])
    n = np.linalg.norm(q)
    if n < 1e-3:
        q, n = np.array([1.0, 0, 0, 0]), 1.0
    w, x, y, z = q / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


@st.composite
def unit_mappings(draw):
    """A device-unit mapping: scale 0.01..1000 deg per unit, offset +-180 deg, either direction."""
    from ptzcal.model import UnitMapping

    return UnitMapping(scale_deg_per_unit=draw(st.floats(0.01, 1000)), offset_deg=draw(st.floats(-180, 180)),
                       direction=draw(st.sampled_from([1, -1])))
