"""Head kinematics: how long a pan-tilt move takes, and the move sampled in the head's state-space model.

All angles are radians, rates rad/s, accelerations rad/s^2 (the formulas are unit-consistent, so degrees
in, degrees out works too for :func:`axis_move_time`). Conventions: ``docs/conventions.md``; usage in
docs/aiming.md.

State ``s = [ψ, τ, ψ', τ']``, ``s(k+1) = A s(k) + B u(k)``,
``A = [[1,0,dt,0],[0,1,0,dt],[0,0,1,0],[0,0,0,1]]``, ``B = [[0,0],[0,0],[b1,0],[0,b2]]``, ``|u| <= 1``.
``b1, b2`` are the rate change in one step at full input, ``b_i = a_i dt`` for an acceleration limit
``a_i`` (the model as written has no dt in B; with dt = 1 s both readings coincide). The time-optimal
one-axis move over ``d`` with rate limit ``v`` and acceleration ``a`` takes ``2 sqrt(d / a)`` when
``d <= v^2 / a``, else ``d / v + v / a``; both axes move at once, the slew time is the larger.

Example
-------
>>> import numpy as np
>>> t = slew_time(np.radians(45), 0.0, np.radians(100), np.radians(100))
>>> round(float(t.total_s), 6)   # 2 sqrt(45 / 100): the rate limit is never reached
1.341641
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .rotations import pose_angles, wrap_angle
from .validate import as_finite, as_float_array, as_points, as_positive

#: at most this many trajectory samples (a guard against --dt 1e-9)
MAX_STEPS = 2_000_000


def _limit(x, name: str) -> np.ndarray:
    """A per-axis limit: scalar (both axes) or (pan, tilt); positive and finite."""
    arr = as_float_array(x, name)
    arr = np.broadcast_to(arr, (2,)) if arr.size in (1, 2) and arr.ndim <= 1 else None
    if arr is None or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise InputError(f"{name} must be one positive number or two (pan, tilt), got {x!r}")
    return arr


def axis_move_time(distance, max_rate, max_accel):
    """Time-optimal rest-to-rest move of one axis over ``|distance|``: bang-bang or trapezoidal.

    ``2 sqrt(d / a)`` when ``d <= v^2 / a`` (never reaches the rate limit), else ``d / v + v / a``.

    >>> float(axis_move_time(50.0, 100.0, 100.0)), float(axis_move_time(300.0, 100.0, 100.0))
    (1.4142135623730951, 4.0)
    """
    d = np.abs(as_finite(distance, "distance"))
    v, a = as_positive(max_rate, "max rate"), as_positive(max_accel, "max acceleration")
    with np.errstate(over="ignore", under="ignore"):
        t = np.where(d <= v * v / a, 2.0 * np.sqrt(d / a), d / v + v / a)
    if not np.isfinite(t).all():
        raise InputError(f"the move time overflows float64: distance {float(d.max()):g} at max rate {v:g} and "
                         f"max acceleration {a:g}")
    return t


@dataclass(frozen=True)
class SlewTime:
    """Time-optimal slew (seconds): per axis and the total (both axes move at once)."""

    pan_s: np.ndarray
    tilt_s: np.ndarray

    @property
    def total_s(self) -> np.ndarray:
        return np.maximum(self.pan_s, self.tilt_s)


def slew_time(delta_pan, delta_tilt, max_rate, max_accel, wrap_pan: bool = True) -> SlewTime:
    """Time-optimal slew for a change of pose (radians), under rate (rad/s) and acceleration (rad/s^2) limits.

    ``max_rate`` / ``max_accel``: one value for both axes or a (pan, tilt) pair. Pan distances are taken
    the shorter way round (wrapped to (-pi, pi]) unless ``wrap_pan=False`` (pass an :class:`AimResult`'s
    ``delta_pan`` as is: it already says which way the head goes).

    >>> import numpy as np
    >>> t = slew_time(np.radians(180), np.radians(10), np.radians(100), np.radians(100))
    >>> round(float(t.pan_s), 6), round(float(t.tilt_s), 6), round(float(t.total_s), 6)   # 1.8 + 1.0; 2 sqrt(0.1)
    (2.8, 0.632456, 2.8)
    """
    v = _limit(max_rate, "max rate")
    a = _limit(max_accel, "max acceleration")
    dp = as_finite(delta_pan, "delta pan")
    dp = wrap_angle(dp) if wrap_pan else dp
    dt = as_finite(delta_tilt, "delta tilt")
    if dt.size and np.abs(dt).max() > np.pi * (1.0 + 1e-12):  # from straight down to straight up at most
        bad = float(dt[np.abs(dt) > np.pi * (1.0 + 1e-12)].flat[0]) if dt.ndim else float(dt)
        raise InputError(f"delta tilt must be within +-pi rad (from straight down to straight up), got {bad:g}: "
                         f"angles are radians (was it degrees? np.radians({bad:g}) = {np.radians(bad):.6g})")
    return SlewTime(pan_s=axis_move_time(dp, v[0], a[0]), tilt_s=axis_move_time(dt, v[1], a[1]))


def head_state_space(dt: float, b) -> tuple[np.ndarray, np.ndarray]:
    """The head's discrete model ``s(k+1) = A s(k) + B u(k)``, ``s = [pan, tilt, pan_rate, tilt_rate]``.

    ``b = (b1, b2)``: rate change per step at full input (``a_i dt``). Returns A (4, 4), B (4, 2).
    """
    b1, b2 = _limit(b, "b")
    dt = as_positive(dt, "time step dt")
    A = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=np.float64)
    B = np.array([[0, 0], [0, 0], [b1, 0], [0, b2]], dtype=np.float64)
    return A, B


def simulate_head(s0, inputs, dt: float, b) -> np.ndarray:
    """States s(0..n) (n + 1, 4) of ``s(k+1) = A s(k) + B u(k)`` for inputs u(0..n-1) (n, 2).

    Closed form of that recurrence for this A and B (no loop over steps):
    ``rate(k) = rate(0) + b cumsum(u)(k - 1)``, ``angle(k) = angle(0) + dt sum_{j<k} rate(j)``.
    """
    s0 = as_float_array(s0, "initial state")
    if s0.shape != (4,) or not np.all(np.isfinite(s0)):
        raise InputError(f"initial state must be 4 finite numbers [pan, tilt, pan_rate, tilt_rate], got {s0.shape}")
    u = as_points(inputs, 2, "inputs", min_count=0)
    dt = as_positive(dt, "time step dt")
    bb = _limit(b, "b")
    with np.errstate(over="ignore", invalid="ignore"):
        rates = s0[2:] + np.vstack([np.zeros((1, 2)), np.cumsum(u * bb, axis=0)])
        angles = s0[:2] + dt * np.vstack([np.zeros((1, 2)), np.cumsum(rates[:-1], axis=0)])
    out = np.hstack([angles, rates])
    if not np.isfinite(out).all():
        raise InputError("the simulated states overflow float64: inputs, b or dt far too large")
    return out


def _scalar_pose(pose, name: str) -> tuple[float, float]:
    pan, tilt = pose_angles(pose, name)
    if pan.ndim or tilt.ndim:
        raise InputError(f"{name} must be two numbers (pan, tilt), got shapes {pan.shape} and {tilt.shape}")
    return float(pan), float(tilt)


def _ceil(x):
    # ceil that does not turn 2.0000000000001 (rounding) into 3
    return np.ceil(np.asarray(x) * (1.0 - 1e-12) - 1e-12)


def _axis_inputs(distance: float, v: float, a: float, dt: float) -> np.ndarray:
    """Inputs u(0..n-1) in [-1, 1] that move one axis rest-to-rest over ``distance`` in the discrete model.

    The rate follows the time-optimal trapezoid sampled on the grid: ramp up m steps, hold the peak
    c + 1 samples, ramp down m steps (n = 2m + c); the peak ``p = d / (dt (m + c))`` makes the sum of
    the rates land exactly on the target. Constraints ``p <= v`` and ``p / m <= a dt`` give, for each m,
    the least c; the m with the fewest steps wins. Vectorized over the candidate m.
    """
    d = abs(distance)
    if d == 0:
        return np.zeros(0)
    with np.errstate(over="ignore", under="ignore", divide="ignore"):
        d_, v_, a_, dt_ = (np.float64(x) for x in (d, v, a, dt))
        ramp = max(_ceil(v_ / (a_ * dt_)), _ceil(np.sqrt(d_ / a_) / dt_))
        cruise = d_ / (v_ * dt_)
    if not (2 * (ramp + 1) <= MAX_STEPS and cruise <= MAX_STEPS):
        raise InputError(f"the move needs more than {MAX_STEPS} steps of dt = {dt} s: use a larger --dt")
    m_max = int(ramp) + 1
    m = np.arange(1, m_max + 1, dtype=np.float64)
    c = np.maximum.reduce([np.zeros_like(m), _ceil(d / (v * dt) - m), _ceil(d / (a * dt * dt * m) - m)])
    n = 2 * m + c
    best = int(np.argmin(n))
    mb, cb, nb = int(m[best]), int(c[best]), int(n[best])
    peak = d / (dt * (mb + cb))
    k = np.arange(nb + 1)
    rate = peak * np.minimum(np.minimum(k / mb, 1.0), (nb - k) / mb)
    u = np.clip(np.diff(rate) / (a * dt), -1.0, 1.0)
    return math.copysign(1.0, distance) * u


@dataclass(frozen=True)
class Trajectory:
    """A sampled head move (radians, rad/s, seconds): arrays (n + 1,), and the inputs (n + 1, 2).

    ``pan`` is unwrapped (continuous across +-pi; wrap it for display), ``inputs[k]`` is u(k) applied
    between samples k and k + 1 (the last row is 0). ``duration_s = n dt`` exceeds the continuous
    time-optimal slew time by less than 2 dt (whole steps, rounding of the ramp length).
    """

    t: np.ndarray
    pan: np.ndarray
    tilt: np.ndarray
    pan_rate: np.ndarray
    tilt_rate: np.ndarray
    inputs: np.ndarray
    dt: float

    @property
    def duration_s(self) -> float:
        return float(self.t[-1])


def plan_move(start, target, max_rate, max_accel, dt: float, wrap_pan: bool = True) -> Trajectory:
    """Simulate the time-optimal move from ``start = (pan, tilt)`` to ``target`` in the state-space model.

    Each axis follows its own time-optimal (bang-bang or trapezoidal) profile under its limits and then
    holds; pan goes the shorter way round (``wrap_pan=False``: straight from start to target, for a head
    whose pan range forbids the short way). ``b_i = max_accel_i dt``. The final state is the target with
    zero rate up to floating-point rounding (tested to 1e-9 rad).

    >>> import numpy as np
    >>> tr = plan_move((0, 0), (np.radians(30), 0), np.radians(100), np.radians(100), 0.01)
    >>> round(float(np.degrees(tr.pan[-1])), 9), abs(float(tr.pan_rate[-1])) < 1e-12, round(tr.duration_s, 2)
    (30.0, True, 1.1)
    """
    dt = as_positive(dt, "time step dt", "seconds")
    v = _limit(max_rate, "max rate")
    a = _limit(max_accel, "max acceleration")
    (p0, t0), (p1, t1) = (_scalar_pose(pose, name) for pose, name in ((start, "start pose"), (target, "target pose")))
    with np.errstate(over="ignore"):
        if not np.isfinite(np.concatenate([a * dt * dt, v * dt])).all():
            raise InputError(f"time step dt = {dt:g} s is too large for the limits (max rate {v.tolist()}, max "
                             f"acceleration {a.tolist()}): their products overflow float64")
    d = (float(wrap_angle(p1 - p0)) if wrap_pan else p1 - p0, t1 - t0)
    per_axis = [_axis_inputs(d[i], v[i], a[i], dt) for i in range(2)]
    n = max(len(x) for x in per_axis)
    u = np.zeros((n + 1, 2))
    for i, ui in enumerate(per_axis):  # two axes, not a loop over samples
        u[: len(ui), i] = ui
    s = simulate_head([p0, t0, 0.0, 0.0], u[:-1], dt, a * dt)
    return Trajectory(t=np.arange(n + 1) * dt, pan=s[:, 0], tilt=s[:, 1], pan_rate=s[:, 2], tilt_rate=s[:, 3],
                      inputs=u, dt=dt)
