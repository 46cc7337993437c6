"""Aiming a PTZ head from a camera file: the pipelines behind ``ptzcal center`` and ``ptzcal predict``.

A :class:`ptzcal.model.Head` (``PTZModel.head_at(zoom)``: the intrinsics at a zoom and the unit mappings) and
poses in degrees or device units in; the geometry (:mod:`ptzcal.geometry.aim`, :mod:`ptzcal.geometry.kinematics`)
runs in radians; results come back as named columns in degrees and device units. Usage in docs/aiming.md.

The edge rules, written once here:

- a tilt beyond +-90 deg (straight up or down) is refused (``--tilt 1e6`` is no pose);
- a pan is reduced to (-180, 180] exactly, in degrees (``math.remainder``), before it becomes radians:
  ``--pan 1e17`` is 1e17 mod 360 = 280 deg = -80 deg, not what is left of 1e17 deg after rounding to radians;
- on a continuous pan axis (``ptz.pan.continuous: true``) the head has no pan travel: moves take the shortest
  way round and device values wrap into one turn; a pan range given with it is a contradiction;
- on a head with a pan range the current pan is read as the angle inside the travel, and the move never
  crosses the gap outside it.

Example
-------
>>> from ptzcal.geometry.camera import Intrinsics
>>> from ptzcal.model import Head
>>> head = Head(Intrinsics(fx=1000, fy=1000, ox=640, oy=360, image_width=1281, image_height=721))
>>> r = center(head, [[1640.0, 360.0]], pan=1e17)       # 1e17 deg is -80 deg: the target is 45 deg right
>>> round(float(r.columns()["pan_deg"][0]), 9), round(float(r.columns()["delta_pan_deg"][0]), 9)
(-35.0, 45.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError, PtzcalError
from .geometry.aim import AimResult, PredictResult, aim, aim_directions, pan_in_travel, predict, rays_from_pixels
from .geometry.head import head_rotation, is_ideal_head
from .geometry.kinematics import SlewTime, Trajectory, plan_move, slew_time
from .geometry.rotations import MAX_TILT_DEG
from .model import DISTORTION_SE_KEYS, Head


def reduce_pan_deg(pan_deg: float) -> float:
    """``pan_deg`` reduced exactly to (-180, 180] (``math.remainder`` is exact for every finite float).

    >>> reduce_pan_deg(1e17), reduce_pan_deg(-180.0), reduce_pan_deg(540.0)   # 10^17 = 280 (mod 360)
    (-80.0, 180.0, 180.0)
    """
    r = math.remainder(float(pan_deg), 360.0)
    return 180.0 if r == -180.0 else r + 0.0


def pose_deg(head: Head, pan, tilt, units: str = "deg", names=("pan", "tilt")) -> tuple[float, float]:
    """A head pose in degrees from one in ``units`` ('deg' or 'device'), pan reduced to (-180, 180] exactly.

    InputError naming ``names`` for a tilt beyond +-90 deg, a non-finite value, or (device units) a value outside
    the axis's device range.
    """
    if units not in ("deg", "device"):
        raise InputError(f"units must be 'deg' or 'device', got {units!r}")
    for value, name in ((pan, names[0]), (tilt, names[1])):
        if not np.isfinite(value):
            raise InputError(f"{name} must be a finite number, got {value!r}")
    pan_deg, tilt_deg = head.deg_from_device(pan, tilt, names) if units == "device" else (float(pan), float(tilt))
    if not abs(tilt_deg) <= MAX_TILT_DEG:
        got = f"{tilt:g} device units = {tilt_deg:g} deg" if units == "device" else f"{tilt_deg:g} deg"
        raise InputError(f"{names[1]} {got} is beyond the physical range of a tilt, -90..90 deg (straight down to "
                         "straight up)")
    return reduce_pan_deg(pan_deg), tilt_deg


def travel_deg(head: Head, pan_range_deg=None, tilt_range_deg=None):
    """(pan travel, tilt range) in degrees (min, max) or None: the given ones, else the model file's.

    A continuous pan axis has no travel; a pan range given for one is refused (naming both).
    """
    continuous = head.pan_continuous
    if continuous and pan_range_deg is not None:
        raise InputError(f"pan range {list(pan_range_deg)} deg contradicts the model's ptz.pan.continuous: true (a "
                         "head that turns without end has no pan travel); drop one of them", source=head.source,
                         key="ptz.pan.continuous")
    pan_rng = None if continuous else (pan_range_deg if pan_range_deg is not None else head.range_deg("pan"))
    tilt_rng = tilt_range_deg if tilt_range_deg is not None else head.range_deg("tilt")
    return pan_rng, tilt_rng


@dataclass(frozen=True)
class CenterResult:
    """What :func:`center` found, in radians inside the results and degrees in :meth:`columns`.

    ``aim``: the commanded targets (clamped with ``clamp``), ``exact``: the unclamped ones (for messages);
    ``pan_from_deg``: the current pan as the head's angle (inside its travel when it has one), so the target's
    unwrapped angle is ``pan_from_deg + delta_pan_deg``; ``slew``, ``trajectory`` and ``track_px`` (the target's
    pixel at every trajectory sample) when asked for.
    """

    head: Head
    pixels: np.ndarray
    aim: AimResult
    exact: AimResult
    pan_from_deg: float
    tilt_from_deg: float
    pan_range_deg: tuple[float, float] | None
    tilt_range_deg: tuple[float, float] | None
    device: bool = False
    slew: SlewTime | None = None
    trajectory: Trajectory | None = None
    track_px: np.ndarray | None = None
    pose_se_deg: tuple[np.ndarray, np.ndarray] | None = None

    def columns(self) -> dict:
        """The output columns (arrays (N,)): u, v, pan_deg, tilt_deg, delta_pan_deg, delta_tilt_deg; the
        device values with device units, reachable/clamped with ranges, the slew times with limits."""
        r = self.aim
        cols = {"u": self.pixels[:, 0], "v": self.pixels[:, 1], "pan_deg": r.pan_deg, "tilt_deg": r.tilt_deg,
                "delta_pan_deg": r.delta_pan_deg, "delta_tilt_deg": r.delta_tilt_deg}
        if self.device:
            pu, tu = self.head.pan_units, self.head.tilt_units
            cols.update(pan_device=pu.device_from_deg(self.pan_from_deg + r.delta_pan_deg),
                        tilt_device=tu.device_from_deg(r.tilt_deg),
                        delta_pan_device=pu.device_delta_from_deg(r.delta_pan_deg),
                        delta_tilt_device=tu.device_delta_from_deg(r.delta_tilt_deg))
        if self.pan_range_deg is not None or self.tilt_range_deg is not None:
            cols["reachable"] = r.reachable
            cols["clamped"] = r.clamped & ~r.reachable
        if self.slew is not None:
            cols.update(slew_time_s=self.slew.total_s, pan_time_s=self.slew.pan_s, tilt_time_s=self.slew.tilt_s)
        if self.pose_se_deg is not None:
            cols.update(pan_se_deg=self.pose_se_deg[0], tilt_se_deg=self.pose_se_deg[1])
        return cols

    def unreachable_message(self, single: bool) -> str | None:
        """Why some targets are out of the head's ranges (the first one's exact pose and the ranges), or None."""
        bad = np.flatnonzero(~self.aim.reachable)
        if not bad.size:
            return None
        i = bad[0]
        where = "target" if single else f"{bad.size} of {len(self.pixels)} targets (first: row {i + 1})"
        ranges = " and ".join(f"{n} [{g[0]:g}, {g[1]:g}] deg" for n, g in (("pan", self.pan_range_deg),
                                                                         ("tilt", self.tilt_range_deg)) if g)
        return (f"{where} at pan {self.exact.pan_deg[i]:.3f}, tilt {self.exact.tilt_deg[i]:.3f} deg "
                f"{'is' if single else 'are'} outside the head's range ({ranges})")


def start_and_travel(head: Head, pan, tilt, units, names, pan_range_deg, tilt_range_deg, clamp, max_rate_deg,
                     max_accel_deg):
    """The current pose in degrees (:func:`pose_deg`) and the travel ranges (:func:`travel_deg`), after the checks
    every aiming command shares: ``clamp`` needs a range, a slew time needs both limits."""
    pan_deg, tilt_deg = pose_deg(head, pan, tilt, units, names)
    pan_rng, tilt_rng = travel_deg(head, pan_range_deg, tilt_range_deg)
    if clamp and pan_rng is None and tilt_rng is None:
        raise InputError("clamp needs a tilt or pan range (given, or in the model file)")
    if (max_rate_deg is None) != (max_accel_deg is None):
        raise InputError("the slew time needs both the rate and the acceleration limits")
    return pan_deg, tilt_deg, pan_rng, tilt_rng


def center(head: Head, pixels, pan=0.0, tilt=0.0, *, units: str = "deg", tilt_range_deg=None, pan_range_deg=None,
           clamp: bool = False, max_rate_deg=None, max_accel_deg=None, trajectory_dt=None,
           names=("pan", "tilt"), pixels_source: str | None = None) -> CenterResult:
    """The pose that brings each pixel (N, 2) to the principal point, from the current pose ``(pan, tilt)``.

    ``units``: of ``pan``, ``tilt`` ('deg' or 'device'; device columns are added). Ranges (degrees, (min, max))
    default to the model file's (:func:`travel_deg`); ``clamp`` gives the nearest reachable pose of targets
    outside them. ``max_rate_deg`` / ``max_accel_deg`` (deg/s, deg/s^2; one value or (pan, tilt)): the slew
    times; with ``trajectory_dt`` (s) also the sampled move of the single pixel (none to an unreachable target).
    ``names``: how errors name the pose arguments (the CLI passes its options); ``pixels_source``: how errors
    about the pixels name them (their file). A head with standard errors (of the intrinsics, ``standard_errors``,
    or of its own errors, ``head_error_se``; from the model file) adds the standard errors of the target pose,
    ``pan_se_deg`` and ``tilt_se_deg`` (:func:`propagate_errors`).
    """
    pan_deg, tilt_deg, pan_rng, tilt_rng = start_and_travel(head, pan, tilt, units, names, pan_range_deg,
                                                            tilt_range_deg, clamp, max_rate_deg, max_accel_deg)
    if trajectory_dt is not None and (max_rate_deg is None or len(pixels) != 1):
        raise InputError("a trajectory needs the rate and acceleration limits and a single pixel")
    pan0, tilt0 = np.radians(pan_deg), np.radians(tilt_deg)
    t_rng = None if tilt_rng is None else np.radians(tilt_rng)
    p_rng = None if pan_rng is None else np.radians(pan_rng)
    try:
        exact = _aim(head.intrinsics, head.head_errors, pixels, pan0, tilt0, tilt_range=t_rng, pan_range=p_rng)
        r = _aim(head.intrinsics, head.head_errors, pixels, pan0, tilt0, tilt_range=t_rng, pan_range=p_rng,
                 clamp=True) if clamp else exact
    except PtzcalError as exc:
        raise exc.with_source(pixels_source) if pixels_source else exc from None
    pan_from_deg = pan_deg if pan_rng is None else float(pan_in_travel(pan_deg, pan_rng, 360.0))
    slew = traj = track = None
    if max_rate_deg is not None:
        rate, accel = np.radians(max_rate_deg), np.radians(max_accel_deg)
        slew = slew_time(r.delta_pan, r.delta_tilt, rate, accel, wrap_pan=False)
        if trajectory_dt is not None and (r.reachable[0] or r.clamped):  # no trajectory to an unreachable pose
            traj, track = _trajectory(head, pixels, (pan0, tilt0), r, rate, accel, trajectory_dt)
    pose_se = None
    if head.has_standard_errors:
        def target(cam, errors):
            t = _aim(cam, errors, pixels, pan0, tilt0, tilt_range=t_rng, pan_range=p_rng, clamp=clamp)
            return t.pan, t.tilt

        pose_se = tuple(np.degrees(e) for e in propagate_errors(target, head, wrap=(0,)))
    return CenterResult(head=head, pixels=np.asarray(pixels, dtype=np.float64), aim=r, exact=exact,
                        pan_from_deg=pan_from_deg, tilt_from_deg=tilt_deg, pan_range_deg=pan_rng,
                        tilt_range_deg=tilt_rng, device=units == "device", slew=slew, trajectory=traj,
                        track_px=track, pose_se_deg=pose_se)


def _aim(cam, head_errors, pixels, pan0, tilt0, **ranges) -> AimResult:
    """:func:`~ptzcal.geometry.aim.aim` through ``cam``, or for a head with errors (``head_errors`` = (δ, ρ)
    radians) the pose whose optical axis points along each pixel's ray ``B(pan0, tilt0; δ, ρ) K^-1 x``
    (:func:`~ptzcal.geometry.aim.aim_directions` with the tilt-axis error)."""
    if is_ideal_head(head_errors):
        return aim(cam, pixels, pan0, tilt0, **ranges)
    d_base = rays_from_pixels(cam, pixels) @ head_rotation(pan0, tilt0, *head_errors).T
    return aim_directions(d_base, pan0, tilt0, tilt_axis_error=head_errors[0], **ranges)


#: central-difference step in each parameter, in its standard errors
_SE_STEP = 1e-3

#: the head's own errors, in the order of ``Head.head_errors`` and ``Head.head_error_se``
HEAD_ERROR_NAMES = ("tilt_axis_error", "base_roll")


def propagate_errors(f, head: Head, wrap=()) -> tuple[np.ndarray, ...]:
    """First-order standard errors of the arrays ``f(intrinsics, head_errors)`` returns (a tuple) from the head's
    ``standard_errors`` (fx, fy, ox, oy, skew, and the distortion's k1, k2) and ``head_error_se`` (tilt-axis
    error δ, base roll ρ), taken as independent (a model file stores errors, not their correlations):
    ``sqrt(sum_q (df/dq sigma_q)^2)``, each derivative by central differences of a step ``1e-3 sigma_q``.
    ``head_errors`` is the (δ, ρ) pair in radians. ``wrap``: indices of outputs that are angles (their
    differences wrapped to (-pi, pi]).
    Checked against Monte Carlo in tests/test_aiming.py.
    """
    params = [(q, sd) for q, sd in (head.standard_errors or {}).items() if sd and _has(head.intrinsics, q)]
    params += [(q, sd) for q, sd in zip(HEAD_ERROR_NAMES, head.head_error_se, strict=True) if sd]
    var = None
    for q, sd in params:  # seven parameters at most, not a loop over data
        h = _SE_STEP * sd
        plus, minus = (f(*_perturbed(head, q, d)) for d in (h, -h))
        terms = []
        for i, (a, b) in enumerate(zip(plus, minus, strict=True)):
            d = np.asarray(a, dtype=np.float64) - b
            if i in wrap:
                d = (d + np.pi) % (2 * np.pi) - np.pi
            terms.append((d / (2 * h) * sd) ** 2)
        var = terms if var is None else [v + t for v, t in zip(var, terms, strict=True)]
    if var is None:
        return tuple(np.zeros(np.shape(a)) for a in f(head.intrinsics, head.head_errors))
    return tuple(np.sqrt(v) for v in var)


def _has(cam, q: str) -> bool:
    """``cam`` has parameter ``q``: every intrinsic, and k1, k2 when its distortion has that coefficient."""
    return q not in DISTORTION_SE_KEYS or len(cam.distortion or ()) > DISTORTION_SE_KEYS.index(q)


def _perturbed(head: Head, q: str, step: float):
    """(intrinsics, head errors) of ``head`` with parameter ``q`` (an intrinsic or a head error) moved by ``step``."""
    cam, errors = head.intrinsics, list(head.head_errors)
    if q in HEAD_ERROR_NAMES:
        errors[HEAD_ERROR_NAMES.index(q)] += step
        return cam, tuple(errors)
    if q in DISTORTION_SE_KEYS:
        coeffs = list(cam.distortion)
        coeffs[DISTORTION_SE_KEYS.index(q)] += step
        return cam.replace(distortion=tuple(coeffs)), tuple(errors)
    return cam.replace(**{q: getattr(cam, q) + step}), tuple(errors)


def _trajectory(head: Head, pixels, start, r: AimResult, rate, accel, dt):
    """The sampled move to the first target as commanded (``delta_pan`` as is: it already says which way round)
    and where the target pixel is at every sample."""
    pan0, tilt0 = start
    traj = plan_move((pan0, tilt0), (pan0 + r.delta_pan[0], r.tilt[0]), rate, accel, dt, wrap_pan=False)
    track = predict(head.intrinsics, pixels, (pan0, tilt0), (traj.pan, traj.tilt),
                    **_errors(head.head_errors)).pixels.reshape(-1, 2)
    return traj, track


def _errors(head_errors) -> dict:
    """Head errors (δ, ρ) as :func:`~ptzcal.geometry.aim.predict` takes them."""
    return dict(zip(HEAD_ERROR_NAMES, head_errors, strict=True))


@dataclass(frozen=True)
class PredictView:
    """Where pixels seen from one pose appear after a move (:func:`predict_view`): the geometry's
    :class:`~ptzcal.geometry.aim.PredictResult` and the poses in degrees."""

    pixels: np.ndarray
    result: PredictResult
    from_deg: tuple[float, float]
    to_deg: tuple[float, float]
    pixel_se_px: tuple[np.ndarray, np.ndarray] | None = None

    def columns(self) -> dict:
        """u_from, v_from, u_to, v_to (NaN behind the camera), in_front, in_view (None without an image size);
        u_to_se_px, v_to_se_px with the head's standard errors."""
        r = self.result
        in_view = r.in_view if r.in_view is not None else np.full(len(self.pixels), None, dtype=object)
        cols = {"u_from": self.pixels[:, 0], "v_from": self.pixels[:, 1], "u_to": r.pixels[:, 0],
                "v_to": r.pixels[:, 1], "in_front": r.in_front, "in_view": in_view}
        if self.pixel_se_px is not None:
            cols.update(u_to_se_px=self.pixel_se_px[0], v_to_se_px=self.pixel_se_px[1])
        return cols


def predict_view(head: Head, pixels, from_pose, to_pose, *, units: str = "deg",
                 names=(("from pan", "from tilt"), ("to pan", "to tilt")),
                 pixels_source: str | None = None) -> PredictView:
    """Where ``pixels`` (N, 2) seen at ``from_pose = (pan, tilt)`` appear at ``to_pose`` (in ``units``), through the
    head's intrinsics, distortion included (undistorted before the rotation, distorted after). ``names``,
    ``pixels_source``: as in :func:`center`. A head with standard errors adds the standard errors of the
    predicted pixel (:func:`propagate_errors`)."""
    p1 = pose_deg(head, *from_pose, units=units, names=names[0])
    p2 = pose_deg(head, *to_pose, units=units, names=names[1])
    try:
        r = predict(head.intrinsics, pixels, tuple(np.radians(p1)), tuple(np.radians(p2)), **_errors(head.head_errors))
    except PtzcalError as exc:
        raise exc.with_source(pixels_source) if pixels_source else exc from None
    se = None
    if head.has_standard_errors:
        def where(cam, errors):
            uv = predict(cam, pixels, tuple(np.radians(p1)), tuple(np.radians(p2)), **_errors(errors)).pixels
            return uv[:, 0], uv[:, 1]

        se = propagate_errors(where, head)
    return PredictView(pixels=np.asarray(pixels, dtype=np.float64), result=r, from_deg=p1, to_deg=p2,
                       pixel_se_px=se)
