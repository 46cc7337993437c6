"""ptzcal.geometry.head: the head with errors and its inverse (pose from an optical-axis direction)."""

from __future__ import annotations

import numpy as np

from ptzcal.geometry.head import head_rotation, pose_from_direction


def test_pose_from_direction_inverts_the_head_rotation():
    rng = np.random.default_rng(3)
    pan, tilt = rng.uniform(-np.pi, np.pi, 2000), rng.uniform(-1.5, 1.5, 2000)
    delta, rho = np.radians(0.8), np.radians(-0.5)
    d = head_rotation(pan, tilt, delta, rho) @ np.array([0.0, 0.0, 1.0]) * rng.uniform(0.5, 3.0, (2000, 1))
    p, t = pose_from_direction(d, delta)
    assert np.abs(np.angle(np.exp(1j * (p - pan)))).max() < 1e-12 and np.abs(t - tilt).max() < 1e-12
    assert ((p > -np.pi) & (p <= np.pi)).all()


def test_pose_from_direction_of_the_ideal_head_is_azimuth_and_elevation():
    p, t = pose_from_direction(np.array([[1.0, -1.0, 0.0]]))
    assert np.allclose(np.degrees([p[0], t[0]]), [90.0, 45.0])  # ray to +x, and up (y down): pan +90, tilt +45
