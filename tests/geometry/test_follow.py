"""Following a moving target (ptzcal.geometry.follow): centred within 1 px once reachable, limits never exceeded."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.errors import InputError
from ptzcal.geometry.camera import Intrinsics
from ptzcal.geometry.follow import follow
from ptzcal.geometry.kinematics import simulate_head
from ptzcal.geometry.world import Mount

CAM = Intrinsics(fx=2000.0, fy=2000.0, ox=959.5, oy=539.5, image_width=1920, image_height=1080,
                 distortion_model="plumb_bob", distortion=(-0.1, 0.02, 0.0, 0.0, 0.0))
MOUNT = Mount.from_angles([0.0, 0.0, 8.0], np.radians(10), np.radians(0.5), np.radians(-0.3))
V, A = np.radians([60.0, 40.0]), np.radians([80.0, 60.0])


def car_track():
    """A car passing at 12 m/s, 25 m in front of the camera, then turning."""
    t = np.linspace(0, 12, 121)
    x = -60 + 12 * t
    y = 25 + 0.15 * np.maximum(t - 6, 0) ** 2
    return t, np.column_stack([x, y, np.zeros_like(t)])


def test_target_centred_within_1px_once_reached_and_limits_kept():
    t, X = car_track()
    r = follow(CAM, MOUNT, t, X, V, A, dt=0.02, start=(np.radians(-90), 0.0))
    t0 = r.first_centred(1.0)
    assert t0 is not None and t0 < 3.0
    after = r.t >= t0
    assert r.error_px[after].max() < 1.0
    assert np.all(np.abs(r.inputs) <= 1.0)
    assert np.all(np.abs(r.pan_rate) <= V[0] * (1 + 1e-12)) and np.all(np.abs(r.tilt_rate) <= V[1] * (1 + 1e-12))
    acc = np.abs(np.diff(np.column_stack([r.pan_rate, r.tilt_rate]), axis=0)) / r.dt
    assert np.all(acc <= A * (1 + 1e-9))
    s = simulate_head([r.pan[0], r.tilt[0], 0, 0], r.inputs[:-1], r.dt, A * r.dt)
    assert np.allclose(s[:, 0], r.pan) and np.allclose(s[:, 3], r.tilt_rate)


def test_pixel_velocity_is_the_derivative_along_the_motion():
    """Each step's pixel velocity is d/dh of the pixel with the target moved by its velocity and the head by its
    rates (central differences), i.e. the image Jacobian wired to the right rates and velocities."""
    from ptzcal.geometry.follow import track_positions
    from ptzcal.geometry.world import project

    t, X = car_track()
    r = follow(CAM, MOUNT, t, X, V, A, dt=0.05, start=(np.radians(-60), np.radians(-15)))
    _, Xdot = track_positions(t, X, r.t)
    h = 1e-6
    plus = project(CAM, MOUNT, r.pan + h * r.pan_rate, r.tilt + h * r.tilt_rate, r.target + h * Xdot).pixels
    minus = project(CAM, MOUNT, r.pan - h * r.pan_rate, r.tilt - h * r.tilt_rate, r.target - h * Xdot).pixels
    ok = r.in_view
    assert ok.sum() > 100
    assert np.allclose(r.pixel_velocity[ok], ((plus - minus) / (2 * h))[ok], rtol=1e-5, atol=1e-3)
    # centred and tracking: the target's pixel hardly moves
    centred = r.t > r.first_centred(1.0) + 0.5
    assert np.median(np.hypot(*r.pixel_velocity[centred].T)) < 50.0


def test_a_target_faster_than_the_head_is_lost_and_found():
    t = np.array([0.0, 2.0, 14.0])
    X = np.array([[-30.0, 5.0, 0.0], [30.0, 5.0, 0.0], [30.0, 5.0, 0.0]])  # passes close by, fast
    r = follow(CAM, MOUNT, t, X, np.radians(20.0), np.radians(20.0), dt=0.02, start=(np.radians(-70), -0.5))
    assert np.all(np.abs(r.pan_rate) <= np.radians(20.0) * (1 + 1e-12))
    assert (~r.in_view).any()
    assert r.error_px[-1] < 1.0  # it catches up once the target stops


def test_bad_track_is_refused():
    with pytest.raises(InputError, match="increase"):
        follow(CAM, MOUNT, [0.0, 0.0], [[0, 1, 0], [1, 1, 0]], V, A)
