"""Follow a moving world target with a rate- and acceleration-limited pan-tilt head (``ptzcal follow``).

The head is today's state-space model (:mod:`ptzcal.geometry.kinematics`): ``s = [pan, tilt, pan_rate,
tilt_rate]``, ``angle(k+1) = angle(k) + dt rate(k)``, ``rate(k+1) = rate(k) + a dt u(k)``, ``|u| <= 1`` (``a`` the
acceleration limit) and ``|rate| <= v``. The desired pose ``d(k)`` centres the target (exact,
:func:`ptzcal.geometry.world.aim_at_world`). Each step chooses u(k), which sets the rate of the step after next,
so it aims at ``d(k+2)``: with the angle ``a1 = angle(k+1)`` already fixed, the error ``e = d(k+1) - a1`` and the
target's own rate ``ff = (d(k+2) - d(k+1)) / dt``, the wished rate is

    r = ff + sign(e) min(|e| / dt, v_stop(|e|)),    v_stop(e) = b dt (sqrt(1/4 + 2 e / (b dt^2)) - 1/2)

(``v_stop`` the largest rate from which whole steps of braking at ``b = 0.8 a`` stop within e; the margin covers
the target's own angular acceleration), clipped to ``+-v``, and
``u = clip((r - rate(k)) / (a dt), -1, 1)``. Once the wish is within the limits this is dead-beat:
``angle(k+2) = d(k+2)`` exactly, so the target sits on the principal point. The states are then recomputed from the
inputs by :func:`ptzcal.geometry.kinematics.simulate_head`, the model itself.

A loop over time steps (a feedback recursion: each input depends on the state), not over points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .kinematics import Trajectory, simulate_head
from .rotations import wrap_angle
from .validate import as_finite, as_points, as_positive
from .world import Mount, aim_at_world, image_jacobian, project

#: the braking curve uses this fraction of the acceleration limit (the rest covers the target's angular
#: acceleration, which the relative error does not see)
BRAKE_MARGIN = 0.8

#: at most this many simulation steps
MAX_STEPS = 2_000_000


@dataclass(frozen=True)
class FollowResult(Trajectory):
    """The head and the target over time: the head's :class:`~ptzcal.geometry.kinematics.Trajectory` (``t``,
    ``pan`` unwrapped, ``tilt``, ``pan_rate``, ``tilt_rate``, ``inputs`` (n, 2) u(k) in [-1, 1], ``dt``; arrays
    (n,), radians, rad/s) and the target's view of it: ``target`` (n, 3) world metres; ``pixels`` (n, 2) the
    target's pixel (NaN behind the camera), ``pixel_velocity`` (n, 2) px/s from the image Jacobian (target velocity
    and head rates), ``in_view`` (n,), ``error_px`` (n,) distance from the principal point, ``desired_pan``,
    ``desired_tilt`` the centring pose, and the limits ``max_rate``, ``max_accel`` (pan, tilt).
    """

    target: np.ndarray
    pixels: np.ndarray
    pixel_velocity: np.ndarray
    in_view: np.ndarray
    error_px: np.ndarray
    desired_pan: np.ndarray
    desired_tilt: np.ndarray
    max_rate: np.ndarray
    max_accel: np.ndarray

    def first_centred(self, tolerance_px: float = 1.0) -> float | None:
        """The first time (s) the target is within ``tolerance_px`` of the principal point, or None."""
        ok = np.flatnonzero(self.error_px <= tolerance_px)
        return float(self.t[ok[0]]) if ok.size else None


def _limits(x, name: str) -> np.ndarray:
    arr = np.broadcast_to(as_finite(x, name), (2,)).astype(np.float64)
    if not (arr > 0).all():
        raise InputError(f"{name} must be positive (one value, or pan and tilt), got {arr.tolist()}")
    return arr


def track_positions(t_track, world_track, t) -> tuple[np.ndarray, np.ndarray]:
    """(positions (n, 3), velocities (n, 3)) of a piecewise-linear track at times t (clamped to its ends)."""
    tt = as_finite(t_track, "track times")
    X = as_points(world_track, 3, "track positions", min_count=2)
    if tt.shape != (len(X),) or not (np.diff(tt) > 0).all():
        raise InputError("track times must increase strictly, one per position")
    pos = np.column_stack([np.interp(t, tt, X[:, i]) for i in range(3)])
    seg = np.clip(np.searchsorted(tt, t, side="right") - 1, 0, len(tt) - 2)
    vel = (X[seg + 1] - X[seg]) / (tt[seg + 1] - tt[seg])[:, None]
    vel[(t < tt[0]) | (t >= tt[-1])] = 0.0
    return pos, vel


def _inputs(desired: np.ndarray, start: np.ndarray, v: np.ndarray, a: np.ndarray, dt: float) -> np.ndarray:
    """Inputs u (n, 2) of the controller in the module doc, for desired angles (n + 2, 2) (pan unwrapped)."""
    n = len(desired) - 2
    u = np.zeros((n, 2))
    angle, rate = start.copy(), np.zeros(2)
    ad = a * dt
    bd = BRAKE_MARGIN * ad  # braking plans with less than the full deceleration: the target's own may need the rest
    for k in range(n):  # the feedback recursion over time steps
        a1 = angle + dt * rate
        e = desired[k + 1] - a1
        ff = (desired[k + 2] - desired[k + 1]) / dt
        stop = bd * (np.sqrt(0.25 + 2 * np.abs(e) / (bd * dt)) - 0.5)
        wish = np.clip(ff + np.sign(e) * np.minimum(np.abs(e) / dt, stop), -v, v)
        u[k] = np.clip((wish - rate) / ad, -1.0, 1.0)
        angle, rate = a1, rate + ad * u[k]
    return u


def follow(intrinsics, mount: Mount, t_track, world_track, max_rate, max_accel, dt: float = 0.02,
           start=(0.0, 0.0), tilt_range=None) -> FollowResult:
    """Simulate the head following a target moving along ``world_track`` (M, 3) at times ``t_track`` (M,)
    from the start pose (at rest); limits in rad/s and rad/s^2 (one value or (pan, tilt)).

    ``tilt_range`` (min, max) radians: the desired tilt is clipped to it (the target leaves the centre there).
    """
    dt = as_positive(dt, "time step dt", "seconds")
    v, a = _limits(max_rate, "max rate"), _limits(max_accel, "max acceleration")
    tt = as_finite(t_track, "track times")
    span = float(tt[-1] - tt[0]) if tt.size else 0.0
    n = int(np.floor(span / dt * (1 + 1e-12))) + 1
    if n > MAX_STEPS:
        raise InputError(f"the track needs {n} steps of dt = {dt:g} s (at most {MAX_STEPS}): use a larger --dt")
    t = tt[0] + dt * np.arange(n + 2)  # two more for the look-ahead
    X, Xdot = track_positions(tt, world_track, t)
    pan_d, tilt_d = aim_at_world(mount, X)
    if tilt_range is not None:
        tilt_d = np.clip(tilt_d, tilt_range[0], tilt_range[1])
    p0, t0 = (float(x) for x in start)
    pan_d = np.unwrap(np.r_[p0, pan_d])[1:]  # continuous, starting next to the head's pan
    desired = np.column_stack([pan_d, tilt_d])
    u = _inputs(desired, np.array([p0, t0]), v, a, dt)
    s = simulate_head([p0, t0, 0.0, 0.0], u[:-1], dt, a * dt)  # the model's own states for u(0..n-2)
    return _observe(intrinsics, mount, t[:n], s, u, X[:n], Xdot[:n], desired[:n], v, a, dt)


def _observe(cam, mount, t, s, u, X, Xdot, desired, v, a, dt) -> FollowResult:
    pan, tilt, pr, tr = s.T
    p = project(cam, mount, pan, tilt, X)
    vel = np.full((len(t), 2), np.nan)
    front = p.depth > 0
    if front.any():
        J = image_jacobian(cam, mount, pan[front], tilt[front], X[front])
        vel[front] = J.velocity(Xdot[front], pr[front], tr[front])
    from .aim import _camera

    c = _camera(cam)
    err = np.hypot(p.pixels[:, 0] - c.ox, p.pixels[:, 1] - c.oy)
    in_view = p.in_view if p.in_view is not None else front
    return FollowResult(t=t, pan=pan, tilt=tilt, pan_rate=pr, tilt_rate=tr, inputs=u, target=X, pixels=p.pixels,
                        pixel_velocity=vel, in_view=in_view, error_px=np.where(np.isfinite(err), err, np.inf),
                        desired_pan=wrap_angle(desired[:, 0]), desired_tilt=desired[:, 1], max_rate=v, max_accel=a,
                        dt=float(dt))
