"""Aiming a pan-tilt head: bring a pixel to the principal point, predict pixels after a move.

All angles are radians. Conventions: ``docs/conventions.md``. Timing the move (slew time, the head's
state-space model, sampled trajectories) lives in :mod:`ptzcal.geometry.kinematics`.

Aim (docs/aiming.md). For a pixel ``(u, v)`` seen from head pose ``(ψ, τ)``::

    d_cam  = K^-1 [u, v, 1]^T
    d_base = B(ψ, τ) d_cam                      B = Ry(ψ) Rx(τ)   (rotations.base_from_camera)
    ψ' = atan2(d_base_x, d_base_z)
    τ' = atan2(-d_base_y, hypot(d_base_x, d_base_z))

After the move ``B(ψ', τ')^T d_base`` is parallel to the optical axis, so the target lands exactly on
the principal point ``(ox, oy)`` (the "image centre" of ``ptzcal center``). The commanded change is
``(wrap(ψ' - ψ), τ' - τ)`` with pan wrapped to (-pi, pi] (the shorter way round), unless a pan range
forbids crossing its gap. Intrinsics with distortion: pixels are undistorted (OpenCV's model) before
``K^-1`` and predictions distorted after.

Predict: ``x2 ~ K R12 K^-1 x1`` with ``R12 = B(ψ2, τ2)^T B(ψ1, τ1)`` (rotations.relative_rotation).

Example
-------
>>> import numpy as np
>>> K = np.array([[1000.0, 0, 640], [0, 1000, 360], [0, 0, 1]])
>>> r = aim(K, [[1640.0, 360.0]])          # 1000 px right of centre: 45 deg to the right
>>> float(np.round(r.delta_pan_deg[0], 9)), float(np.round(abs(r.delta_tilt_deg[0]), 9))
(45.0, 0.0)
>>> p = predict(K, [[1640.0, 360.0]], (0.0, 0.0), (r.pan[0], r.tilt[0]))
>>> np.round(p.pixels, 6)
array([[640., 360.]])
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import EstimationError, InputError
from .camera import Intrinsics
from .head import pose_from_direction, relative_head_rotation
from .homography import rotation_homography
from .limits import MAX_PIXEL_PX
from .rotations import as_tilt, pose_angles, relative_rotation, wrap_angle
from .validate import as_finite, as_float_array, as_image_size, as_points

#: pixels per block in :func:`aim` (cache-sized)
_BLOCK = 8192

def _camera(intrinsics_or_K) -> Intrinsics:
    """Intrinsics from an :class:`Intrinsics` or a 3x3 K (validated: finite, non-zero focal lengths)."""
    if isinstance(intrinsics_or_K, Intrinsics):
        return intrinsics_or_K
    return Intrinsics.from_K(intrinsics_or_K)


def _angle(a, name: str) -> np.ndarray:
    return as_finite(a, name)


def _pose_for(a, n: int, name: str) -> np.ndarray:
    """A pose angle for n pixels: a scalar or an (n,) array (InputError otherwise)."""
    arr = _angle(a, name)
    if arr.ndim != 0 and arr.shape != (n,):
        raise InputError(f"{name} must be one number or one per pixel ({n},), got shape {arr.shape}")
    return arr


#: pixels farther than this from the origin are refused: squares of their rays would overflow float64
_MAX_PIXEL = MAX_PIXEL_PX  # (geometry/limits.py)


def _pixels(pixels) -> np.ndarray:
    """Finite pixels (N, 2), N >= 1, within ``_MAX_PIXEL`` of the image origin; InputError otherwise."""
    px = as_points(pixels, 2, "pixels")
    if max(px.max(), -px.min()) > _MAX_PIXEL:  # two reductions, no temporary: this is on the hot path
        i = int(np.flatnonzero(np.abs(px).max(axis=1) > _MAX_PIXEL)[0])
        raise InputError(f"pixels must lie within {_MAX_PIXEL:g} px of the image, got ({px[i, 0]:g}, {px[i, 1]:g}) "
                         f"at row {i}")
    return px


def _normalized_from_pixels(K, pixels) -> np.ndarray:
    """``(x, y)`` with ``[x, y, 1] = K^-1 [u, v, 1]``: back-substitution through the upper-triangular K."""
    fx, s, ox, fy, oy = K[0, 0], K[0, 1], K[0, 2], K[1, 1], K[1, 2]
    y = (pixels[..., 1] - oy) / fy
    x = (pixels[..., 0] - ox - s * y) / fx
    return np.stack([x, y], axis=-1)


def _distortion(cam: Intrinsics) -> np.ndarray | None:
    """The OpenCV distortion coefficients, or None when there are none (or all are zero)."""
    d = np.asarray(cam.distortion, dtype=np.float64)
    return d if d.size and np.any(d != 0) else None


#: undistortPoints runs 5 iterations by default (about 1e-7 in normalized units); iterate to convergence
_UNDISTORT_CRITERIA = (3, 50, 1e-15)  # cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS


def rays_from_pixels(intrinsics_or_K, pixels) -> np.ndarray:
    """Camera-frame rays ``d_cam = K^-1 [u, v, 1]^T`` of pixels (N, 2); returns (N, 3) with z = 1.

    For :class:`Intrinsics` with distortion, the normalized coordinates are undistorted first
    (``cv2.undistortPoints`` with identity K, iterated to convergence; OpenCV's model acts on the
    normalized coordinates, so skew stays in K).
    """
    cam = _camera(intrinsics_or_K)
    px = _pixels(pixels)
    xy = _normalized_from_pixels(cam.K, px)
    dist = _distortion(cam)
    if dist is not None and len(xy):
        xy = cv2.undistortPoints(xy.reshape(-1, 1, 2), np.eye(3), dist,
                                 criteria=_UNDISTORT_CRITERIA).reshape(-1, 2)
    lost = ~np.isfinite(xy).all(axis=1)
    if lost.any():
        i = int(np.flatnonzero(lost)[0])
        raise EstimationError(f"pixel ({px[i, 0]:g}, {px[i, 1]:g}) at row {i} gives no direction ({int(lost.sum())} "
                              f"of {len(lost)} pixels): undistortion failed, is it far outside the image?")
    return np.column_stack([xy, np.ones(len(xy))])


def pixels_from_rays(intrinsics_or_K, rays) -> np.ndarray:
    """Pixels (..., 2) of camera-frame rays (..., 3) with z > 0: ``K [x/z, y/z, 1]``, distorted if the
    intrinsics carry distortion (``cv2.projectPoints`` with identity K, then K with skew)."""
    cam = _camera(intrinsics_or_K)
    d = as_finite(rays, "rays")
    if d.ndim == 0 or d.shape[-1] != 3:
        raise InputError(f"rays must have shape (..., 3), got {tuple(d.shape)}")
    if d.size and not (d[..., 2] > 0).all():
        z = d[..., 2][~(d[..., 2] > 0)].flat[0]
        raise InputError(f"rays must point in front of the camera (z > 0), got z = {z:g}")
    with np.errstate(over="ignore"):
        xy = d[..., :2] / d[..., 2:3]
    if not np.isfinite(xy).all():
        raise InputError("rays must not be (nearly) parallel to the image plane: x/z or y/z overflows")
    dist = _distortion(cam)
    if dist is not None and xy.size:
        flat = np.column_stack([xy.reshape(-1, 2), np.ones(xy.size // 2)])
        xy = cv2.projectPoints(flat, np.zeros(3), np.zeros(3), np.eye(3), dist)[0].reshape(xy.shape)
    K = cam.K
    with np.errstate(over="ignore", invalid="ignore"):
        u = K[0, 0] * xy[..., 0] + K[0, 1] * xy[..., 1] + K[0, 2]
        v = K[1, 1] * xy[..., 1] + K[1, 2]
    out = np.stack([u, v], axis=-1)
    if not np.isfinite(out).all():
        raise InputError("rays far outside the field of view: their pixels overflow float64")
    return out


def _image_radius(cam: Intrinsics, size) -> float:
    """Largest undistorted normalized radius of the image corners: nothing farther out is in view.

    Guards against the distortion polynomial folding far-away points back into the image.
    """
    w, h = size
    corners = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [-0.5, h - 0.5], [w - 0.5, h - 0.5]])
    return float(np.max(np.hypot(*rays_from_pixels(cam, corners)[:, :2].T)))


def _rotate(R, d) -> np.ndarray:
    """``R @ d`` for R (3, 3) or (M, 3, 3) and d (N, 3), broadcasting M against N.

    einsum, not ``d @ R.T``: a (N, 3) x (3, 3) matmul goes through BLAS and was 20x slower here.
    """
    return np.einsum("...ij,...j->...i", R, d)


@dataclass(frozen=True)
class AimResult:
    """Where to point the head so each pixel lands on the principal point (radians, arrays (N,)).

    ``pan``, ``tilt``: the target (absolute) pose, pan in (-pi, pi]; ``delta_pan``, ``delta_tilt``: the
    commanded change from the current pose. ``delta_pan`` is wrapped to (-pi, pi] (the shorter way
    round) unless a pan range forbids crossing its gap, when it is the other way round (|delta| > pi).
    ``reachable``: the exact target is inside the ranges (all True without ranges); ``clamped``: the
    pose of an unreachable target was clipped to the ranges.
    """

    pan: np.ndarray
    tilt: np.ndarray
    delta_pan: np.ndarray
    delta_tilt: np.ndarray
    reachable: np.ndarray
    clamped: bool = False

    @property
    def pan_deg(self) -> np.ndarray:
        return np.degrees(self.pan)

    @property
    def tilt_deg(self) -> np.ndarray:
        return np.degrees(self.tilt)

    @property
    def delta_pan_deg(self) -> np.ndarray:
        return np.degrees(self.delta_pan)

    @property
    def delta_tilt_deg(self) -> np.ndarray:
        return np.degrees(self.delta_tilt)


#: a pan travel wider than this (radians, two turns) is no head's: degrees passed as radians
MAX_PAN_TRAVEL = 4 * np.pi


def _range(value, name: str) -> tuple[float, float] | None:
    """(min, max) radians of a range; a tilt range within +-pi/2, a pan range at most two turns wide."""
    if value is None:
        return None
    arr = (as_tilt(value, name) if name.startswith("tilt") else _angle(value, name)).reshape(-1)
    if arr.size != 2 or not arr[0] <= arr[1]:
        raise InputError(f"{name} must be (min, max) with min <= max, got {value!r}")
    if arr[1] - arr[0] > MAX_PAN_TRAVEL:
        raise InputError(f"{name} ({arr[0]:g}, {arr[1]:g}) is {arr[1] - arr[0]:g} rad wide, more than two turns: "
                         f"angles are radians (was it degrees? np.radians gives ({np.radians(arr[0]):.6g}, "
                         f"{np.radians(arr[1]):.6g}))")
    return float(arr[0]), float(arr[1])


def pan_in_travel(pan, pan_range, turn: float = 2 * np.pi) -> np.ndarray:
    """The current pan as the head's angle inside its travel ``pan_range = (lo, hi)``: ``pan + k turn`` in
    ``[lo, lo + turn)`` (e.g. 200 deg is -160 deg on a -170..170 deg head). ``turn``: 2 pi (radians) or 360
    (degrees). InputError when that angle is beyond ``hi`` (the pan is in the travel's gap).

    >>> float(pan_in_travel(200.0, (-170.0, 170.0), 360.0))
    -160.0
    """
    lo, hi = pan_range
    pan = np.asarray(pan, dtype=np.float64)
    inside = pan + turn * np.ceil((lo - pan) / turn)
    if np.any(inside > hi):
        bad = np.broadcast_to(pan, inside.shape)[inside > hi].flat[0]
        to_deg = 360.0 / turn
        raise InputError(f"the current pan {bad * to_deg:.6g} deg is outside the pan range "
                         f"[{lo * to_deg:.6g}, {hi * to_deg:.6g}] deg")
    return inside


def _pan_move(pan, delta_short, pan_range, clamp: bool):
    """(delta, reachable) for a pan range ``(lo, hi)``, an interval of unwrapped head angles.

    The head moves along the interval, so the target ``pan + delta`` must lie in it: the shorter way
    round when it does, else the other way (delta -+ 2 pi), else unreachable (the target is in the gap);
    with ``clamp`` the nearer end of the range.
    """
    lo, hi = pan_range
    delta_long = delta_short - np.copysign(2 * np.pi, delta_short)
    ok_short = (pan + delta_short >= lo) & (pan + delta_short <= hi)
    ok_long = (pan + delta_long >= lo) & (pan + delta_long <= hi)
    delta = np.where(ok_short | ~ok_long, delta_short, delta_long)
    reachable = ok_short | ok_long
    if clamp:
        # nearest reachable axis: the range end closer (in angle) to the target
        ends = np.stack([np.broadcast_to(lo - pan, delta.shape), np.broadcast_to(hi - pan, delta.shape)])
        gap = np.abs(wrap_angle(ends - delta_short))
        delta = np.where(reachable, delta, np.where(gap[0] <= gap[1], ends[0], ends[1]))
    return delta, reachable


def _aim_angles(cam: Intrinsics, px: np.ndarray, pan, tilt) -> tuple[np.ndarray, np.ndarray]:
    """(wrapped pan change, target tilt) for pixels, one pass over the N pixels.

    ``d_base = Ry(ψ) Rx(τ) d_cam``; the pan rotation Ry(ψ) only adds ψ to the azimuth and keeps
    ``hypot(x, z)`` and y, so with ``d1 = Rx(τ) d_cam`` (= [x, c y - s z, s y + c z]):
    ``ψ' - ψ = atan2(d1_x, d1_z)`` (already in [-pi, pi]) and ``τ' = atan2(-d1_y, hypot(d1_x, d1_z))``,
    i.e. ``pan_tilt_from_direction(d1)`` computed without forming (N, 3) arrays.
    """
    if _distortion(cam) is None:
        # K^-1 [u, v, 1] by back-substitution, in place (this function is the hot path of ``aim``)
        y = px[:, 1] - cam.oy
        y /= cam.fy
        x = px[:, 0] - cam.ox
        if cam.skew:
            x -= cam.skew * y
        x /= cam.fx
        z = 1.0
    else:
        x, y, z = rays_from_pixels(cam, px).T
    c, s = np.cos(tilt), np.sin(tilt)
    z1 = s * y
    z1 += c * z
    y1 = np.multiply(y, c, out=y) if y.flags.writeable and np.ndim(c) == 0 else c * y
    y1 -= s * z
    delta_pan = np.arctan2(x, z1)
    # hypot(x, z1) as sqrt(x^2 + z1^2): np.hypot is 10x slower, and |x|, |z1| are far from overflow
    np.multiply(x, x, out=x)
    np.multiply(z1, z1, out=z1)
    np.add(x, z1, out=x)
    np.sqrt(x, out=x)
    np.negative(y1, out=y1)
    tilt_t = np.arctan2(y1, x)
    np.add(delta_pan, 2 * np.pi, out=delta_pan, where=delta_pan == -np.pi)  # (-pi, pi]
    return delta_pan, tilt_t


def _wrap_sum(pan, delta) -> np.ndarray:
    """``wrap(pan + delta)`` to (-pi, pi] for delta in (-pi, pi]: one correction each way after wrapping pan."""
    out = np.asarray(wrap_angle(pan) + delta, dtype=np.float64)
    np.subtract(out, 2 * np.pi, out=out, where=out > np.pi)
    np.add(out, 2 * np.pi, out=out, where=out <= -np.pi)
    return out


def _aim_fast(cam: Intrinsics, px: np.ndarray, pan: float, tilt: float):
    """The hot path of :func:`aim` (one pose, no distortion): (delta_pan, tilt target, pan target, delta_tilt).

    ``K^-1`` and ``Rx(τ)`` folded into affine functions of the centred pixel ``(du, dv) = (u - ox, v - oy)``::

        x   = du / fx - skew dv / (fx fy)
        -y1 = -(cos τ dv / fy - sin τ) = -cos τ / fy dv + sin τ
        z1  = sin τ dv / fy + cos τ

    then ``ψ' - ψ = atan2(x, z1)`` and ``τ' = atan(-y1 / hypot(x, z1))`` (the hypot is 0 only for a ray
    straight up or down, where the quotient is +-inf and atan gives +-pi/2, as atan2 would). Where z1 > 0
    (the target is ahead of the base's x-y plane: almost always) ``atan2(x, z1) = atan(x / z1)``, at half
    the cost; the few pixels with z1 <= 0 get atan2. All passes run on blocks of ``_BLOCK`` pixels that stay
    in the CPU cache, writing into the output arrays (no (N, 3) rays, no full-size temporaries).
    """
    n = len(px)
    ct, st = math.cos(tilt), math.sin(tilt)
    a_u, a_v = 1.0 / cam.fx, -cam.skew / cam.fx / cam.fy  # (no fx fy product: it underflows for absurd focals)
    b_v, c_v = -ct / cam.fy, st / cam.fy
    p0 = float(wrap_angle(pan))
    # one allocation for the four outputs (rows): four separate 8 MB arrays took 2 ms each of first-touch page
    # faults here at 10^6 pixels, one (4, N) block 0.4 ms per row
    delta_pan, tilt_t, pan_t, delta_tilt = np.empty((4, n))
    m = min(n, _BLOCK)
    x, ny, z = np.empty(m), np.empty(m), np.empty(m)
    # x / z1 at z1 = 0 is replaced by atan2 below; overflow (absurd focal lengths) ends as a non-finite direction,
    # which aim() refuses
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for lo in range(0, n, _BLOCK):  # a loop over blocks of pixels, not over pixels
            sl = slice(lo, lo + _BLOCK)
            k = min(_BLOCK, n - lo)
            xb, nyb, zb = x[:k], ny[:k], z[:k]
            np.subtract(px[sl, 1], cam.oy, out=zb)  # dv
            np.multiply(zb, b_v, out=nyb)
            nyb += st  # -y1
            np.subtract(px[sl, 0], cam.ox, out=xb)  # du
            xb *= a_u
            if a_v:
                xb += a_v * zb
            zb *= c_v
            zb += ct  # z1
            d = delta_pan[sl]
            np.divide(xb, zb, out=d)
            np.arctan(d, out=d)
            if zb.min() <= 0.0:  # a reduction, no mask, in the common case
                back = zb <= 0.0
                # "+ 0.0" turns -0.0 into +0.0: atan2(-0.0, z < 0) would be -pi, outside (-pi, pi]
                d[back] = np.arctan2(xb[back] + 0.0, zb[back])
            np.multiply(xb, xb, out=xb)
            np.multiply(zb, zb, out=zb)
            xb += zb
            np.sqrt(xb, out=xb)  # hypot(x, z1); np.hypot is 10x slower and nothing here overflows
            t = tilt_t[sl]
            np.divide(nyb, xb, out=t)
            np.arctan(t, out=t)
            np.subtract(t, tilt, out=delta_tilt[sl])
            p = pan_t[sl]
            np.add(d, p0, out=p)  # wrap(pan + delta): one correction, only on the side p0 pushes towards
            if (p0 > 0 and p.max() > np.pi) or (p0 < 0 and p.min() <= -np.pi):
                p[p > np.pi if p0 > 0 else p <= -np.pi] -= math.copysign(2 * np.pi, p0)
    return delta_pan, tilt_t, pan_t, delta_tilt


def aim(intrinsics_or_K, pixels, pan=0.0, tilt=0.0, tilt_range=None, clamp: bool = False,
        pan_range=None) -> AimResult:
    """Absolute pan/tilt (radians) that bring each pixel to the principal point, exact at any tilt.

    ``intrinsics_or_K``: :class:`Intrinsics` or 3x3 K (skew allowed); ``pixels``: (N, 2) or (2,);
    ``pan``, ``tilt``: the current pose, scalars or (N,) arrays. Formula in the module docstring.
    ``tilt_range=(min, max)`` marks targets outside it ``reachable = False``; with ``clamp`` their tilt
    is clipped to the range (the nearest reachable optical axis: same pan, tilt at the limit).
    ``pan_range=(min, max)``: the head's pan travel in unwrapped angles containing the current pan
    (e.g. (-170, 170) deg): the move may not cross the gap outside it (see :func:`_pan_move`).

    >>> import numpy as np
    >>> K = np.array([[1000.0, 0, 500], [0, 1000, 500], [0, 0, 1]])
    >>> r = aim(K, [[500.0, 0.0]], tilt_range=(np.radians(-10), np.radians(10)), clamp=True)
    >>> bool(r.reachable[0]), round(float(r.tilt_deg[0]), 6)   # 26.6 deg up, clipped to 10
    (False, 10.0)
    """
    cam = _camera(intrinsics_or_K)
    px = _pixels(pixels)
    pan = _pose_for(pan, len(px), "pan")
    tilt = as_tilt(_pose_for(tilt, len(px), "tilt"), "tilt")
    delta_tilt = None
    if np.ndim(pan) == 0 and np.ndim(tilt) == 0 and _distortion(cam) is None:
        delta_pan, tilt_t, pan_t, delta_tilt = _aim_fast(cam, px, float(pan), float(tilt))
    elif np.ndim(tilt) == 0 and len(px) > _BLOCK:
        # blocks of pixels stay in the CPU cache: about 2x faster at 10^6 pixels than whole arrays
        delta_pan, tilt_t = np.empty(len(px)), np.empty(len(px))
        for i in range(0, len(px), _BLOCK):  # a loop over blocks of 8192 pixels, not over pixels
            delta_pan[i:i + _BLOCK], tilt_t[i:i + _BLOCK] = _aim_angles(cam, px[i:i + _BLOCK], pan, tilt)
        pan_t = _wrap_sum(pan, delta_pan)
    else:
        delta_pan, tilt_t = _aim_angles(cam, px, pan, tilt)
        pan_t = _wrap_sum(pan, delta_pan)
    lost = ~(np.isfinite(delta_pan) & np.isfinite(tilt_t))
    if lost.any():  # e.g. a pixel far outside the image, where the distortion model cannot be inverted
        i = int(np.flatnonzero(lost)[0])
        raise EstimationError(f"pixel ({px[i, 0]:g}, {px[i, 1]:g}) at row {i} gives no direction ({int(lost.sum())} "
                              f"of {len(lost)} pixels): undistortion failed, is it far outside the image?")
    return _limits(pan, tilt, pan_t, tilt_t, delta_pan, delta_tilt, tilt_range, pan_range, clamp)


def aim_directions(d_base, pan=0.0, tilt=0.0, tilt_range=None, clamp: bool = False, pan_range=None,
                   tilt_axis_error: float = 0.0) -> AimResult:
    """:func:`aim` for base-frame directions ``d_base`` (N, 3) instead of pixels (e.g. world points seen
    through a mount, ``ptzcal center --world``): the pose ``pan_tilt_from_direction(d)``, with the same
    wrapping and ranges. ``tilt_axis_error`` (radians): the pose of a head whose tilt axis leans by it
    (:func:`ptzcal.geometry.head.pose_from_direction`)."""
    from .rotations import pan_tilt_from_direction

    d = as_points(d_base, 3, "directions")
    pan = _pose_for(pan, len(d), "pan")
    tilt = _pose_for(tilt, len(d), "tilt")
    pan_abs, tilt_t = pose_from_direction(d, tilt_axis_error) if tilt_axis_error else pan_tilt_from_direction(d)
    delta_pan = wrap_angle(pan_abs - pan)
    return _limits(pan, tilt, _wrap_sum(pan, delta_pan), tilt_t, delta_pan, None, tilt_range, pan_range, clamp)


def _limits(pan, tilt, pan_t, tilt_t, delta_pan, delta_tilt, tilt_range, pan_range, clamp) -> AimResult:
    """The :class:`AimResult` of target poses under the tilt and pan ranges (see :func:`aim`)."""
    reachable = np.ones(tilt_t.shape, dtype=bool)
    t_rng, p_rng = _range(tilt_range, "tilt range"), _range(pan_range, "pan range")
    if t_rng is not None:
        reachable &= (tilt_t >= t_rng[0]) & (tilt_t <= t_rng[1])
        if clamp:
            tilt_t = np.clip(tilt_t, t_rng[0], t_rng[1])
            delta_tilt = None
    if p_rng is not None:
        pan = pan_in_travel(pan, p_rng)
        delta_pan, pan_ok = _pan_move(pan, delta_pan, p_rng, clamp)
        reachable &= pan_ok
        pan_t = wrap_angle(pan + delta_pan)
    if delta_tilt is None:
        delta_tilt = tilt_t - tilt
    return AimResult(pan=pan_t, tilt=tilt_t, delta_pan=delta_pan, delta_tilt=delta_tilt,
                     reachable=reachable, clamped=bool(clamp and (t_rng or p_rng) is not None))


def aim_shortcut(intrinsics_or_K, pixels, pan=0.0, tilt=0.0) -> AimResult:
    """The common approximation ``ψ' = ψ + atan((u - ox) / fx)``, ``τ' = τ + atan((oy - v) / fy)``.

    Exact only at zero tilt along the image axes; kept to measure its error (docs/aiming.md).
    """
    cam = _camera(intrinsics_or_K)
    px = _pixels(pixels)
    pan, tilt = _pose_for(pan, len(px), "pan"), as_tilt(_pose_for(tilt, len(px), "tilt"), "tilt")
    dpan = np.arctan((px[:, 0] - cam.ox) / cam.fx)
    dtilt = np.arctan((cam.oy - px[:, 1]) / cam.fy)
    return AimResult(pan=wrap_angle(pan + dpan), tilt=tilt + dtilt, delta_pan=dpan, delta_tilt=dtilt,
                     reachable=np.ones(dpan.shape, dtype=bool))


@dataclass(frozen=True)
class PredictResult:
    """Where pixels appear after a head move.

    ``pixels`` (N, 2): the predicted ``(u, v)``, NaN where the point is behind the camera
    (``in_front`` False); ``depth`` (N,): camera-2 z of the unit-z ray (> 0 in front);
    ``in_view`` (N,) bool, or None when the image size is unknown.
    """

    pixels: np.ndarray
    depth: np.ndarray
    in_front: np.ndarray
    in_view: np.ndarray | None


def in_image(pixels, image_size) -> np.ndarray:
    """True where ``(u, v)`` lies on the image ``(width, height)``: ``-0.5 <= u <= W - 0.5`` (same for v).

    Pixel centres are at integer coordinates (OpenCV), so the image covers half a pixel beyond them.
    NaN pixels are outside. ``pixels`` (..., 2); returns a boolean array (...).

    >>> in_image([[-0.5, 0.0], [639.6, 10.0]], (640, 480)).tolist()
    [True, False]
    """
    w, h = as_image_size(image_size)
    pixels = as_float_array(pixels, "pixels")
    if pixels.shape[-1:] != (2,):
        raise InputError(f"pixels must have shape (..., 2), got {pixels.shape}")
    u, v = pixels[..., 0], pixels[..., 1]
    with np.errstate(invalid="ignore"):
        return (u >= -0.5) & (u <= w - 0.5) & (v >= -0.5) & (v <= h - 0.5)


def predict(intrinsics_or_K, pixels, from_pose, to_pose, image_size=None, tilt_axis_error: float = 0.0,
            base_roll: float = 0.0) -> PredictResult:
    """Where pixels seen from head pose ``from_pose = (pan, tilt)`` appear at ``to_pose`` (radians).

    ``x2 ~ K R12 K^-1 x1``, ``R12 = B(ψ2, τ2)^T B(ψ1, τ1)``: the pure-rotation homography (with the
    intrinsics' distortion removed before and applied after, when they carry any). Poses may be
    scalars or arrays (M,) (e.g. the samples of a trajectory), broadcast against the N pixels.
    ``image_size`` (width, height) defaults to the intrinsics' own; without one ``in_view`` is None.
    ``tilt_axis_error``, ``base_roll`` (radians): a head with errors, ``B = Ry(ψ) Rz(δ) Rx(τ) Rz(ρ)``
    (:mod:`ptzcal.geometry.head`).

    >>> import numpy as np
    >>> K = np.array([[1000.0, 0, 640], [0, 1000, 480], [0, 0, 1]])
    >>> r = predict(K, [[640.0, 480.0]], (0, 0), (np.radians(10), 0))   # pan right: scene moves left
    >>> np.round(r.pixels, 1)
    array([[463.7, 480. ]])
    """
    cam = _camera(intrinsics_or_K)
    px = _pixels(pixels)
    (p1, t1), (p2, t2) = (pose_angles(from_pose, "from pose"), pose_angles(to_pose, "to pose"))
    if tilt_axis_error or base_roll:
        R12 = relative_head_rotation((p1, t1), (p2, t2), tilt_axis_error, base_roll)
    else:
        R12 = relative_rotation(p1, t1, p2, t2)
    if R12.ndim > 3 or (R12.ndim == 3 and len(R12) not in (1, len(px)) and len(px) != 1):
        raise InputError(f"poses must be scalars or arrays (M,) with M = 1 or M = the {len(px)} pixels, or one pixel "
                         f"with any M; got poses of shape {R12.shape[:-2]}")
    if R12.ndim == 2 and _distortion(cam) is None:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # degenerate K: refused just below
            uv, depth = _homography(rotation_homography(cam.K, R12), px)
        in_front = depth > 0
    else:
        d2 = _rotate(R12, rays_from_pixels(cam, px))  # camera-2 rays
        depth = d2[..., 2]
        in_front = depth > 0
        uv = np.full(d2.shape[:-1] + (2,), np.nan)
        uv[in_front] = pixels_from_rays(cam, d2[in_front])
    lost = ~np.isfinite(depth) | (in_front & ~np.isfinite(uv).all(axis=-1))
    if lost.any():
        i = np.argwhere(lost)[0]
        raise EstimationError(f"pixel ({px[i[-1], 0]:g}, {px[i[-1], 1]:g}) gives no finite ray after the move: the "
                              f"intrinsics are degenerate (fx = {cam.fx:g}, fy = {cam.fy:g} px)")
    size = image_size if image_size is not None else cam.image_size
    in_view = None
    if size is not None:
        in_view = in_image(uv, size) & in_front
        if _distortion(cam) is not None:
            with np.errstate(divide="ignore", invalid="ignore"):
                radius = np.hypot(d2[..., 0], d2[..., 1]) / depth
            in_view &= radius <= _image_radius(cam, size) * (1 + 1e-9)
    return PredictResult(pixels=uv, depth=depth, in_front=in_front, in_view=in_view)


def _homography(H, px) -> tuple[np.ndarray, np.ndarray]:
    """``x2 ~ H [u, v, 1]`` for pixels (N, 2), one pass per component: (pixels (N, 2), w (N,)).

    ``w`` is the camera-2 depth of the ray with camera-1 depth 1 (K's last row is [0, 0, 1]); pixels
    with ``w <= 0`` are behind the camera and get NaN.
    """
    u, v = px[:, 0], px[:, 1]
    w = H[2, 0] * u + H[2, 1] * v + H[2, 2]
    out = np.full(px.shape, np.nan)
    front = w > 0
    np.divide(H[0, 0] * u + H[0, 1] * v + H[0, 2], w, out=out[:, 0], where=front)
    np.divide(H[1, 0] * u + H[1, 1] * v + H[1, 2], w, out=out[:, 1], where=front)
    return out, w
