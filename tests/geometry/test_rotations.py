"""Sign tests and identities for the rotation conventions (docs/conventions.md)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

from ptzcal.geometry.rotations import (
    Rx,
    Ry,
    Rz,
    base_from_camera,
    nearest_rotation,
    pan_tilt_from_direction,
    relative_rotation,
    rotation_from_rotvec,
    rotvec_from_rotation,
    wrap_deg,
)
from tests.strategies import pan_tilt, rotations


def project(K, d):
    p = K @ d
    return p[:2] / p[2]


def test_sign_pan_right_moves_scene_left():
    # docs/conventions.md: after panning +10 deg with f = 1000, the old centre point is at u = ox - 176.3
    K = np.array([[1000.0, 0, 640], [0, 1000, 480], [0, 0, 1]])
    R12 = relative_rotation(0.0, 0.0, np.radians(10), 0.0)
    u, v = project(K, R12 @ np.array([0, 0, 1.0]))
    assert abs(u - (640 - 176.327)) < 1e-3
    assert abs(v - 480) < 1e-9


def test_sign_tilt_up_moves_scene_down():
    K = np.array([[1000.0, 0, 640], [0, 1000, 480], [0, 0, 1]])
    R12 = relative_rotation(0.0, 0.0, 0.0, np.radians(10))
    u, v = project(K, R12 @ np.array([0, 0, 1.0]))
    assert abs(u - 640) < 1e-9
    assert v > 480 + 170  # scene moved down in the image


def test_positive_pan_looks_right_positive_tilt_looks_up():
    axis = base_from_camera(np.radians(30), 0.0) @ [0, 0, 1]
    assert axis[0] > 0  # towards +x (right)
    axis = base_from_camera(0.0, np.radians(30)) @ [0, 0, 1]
    assert axis[1] < 0  # towards -y (up in the OpenCV frame)


def test_elementary_rotations_match_design_matrices():
    a = 0.3
    c, s = np.cos(a), np.sin(a)
    np.testing.assert_allclose(Rx(a), [[1, 0, 0], [0, c, -s], [0, s, c]])
    np.testing.assert_allclose(Ry(a), [[c, 0, s], [0, 1, 0], [-s, 0, c]])
    np.testing.assert_allclose(Rz(a), [[c, -s, 0], [s, c, 0], [0, 0, 1]])


@settings(deadline=None)
@given(pan_tilt(), pan_tilt())
def test_relative_rotation_closed_form(p1, p2):
    (a1, t1), (a2, t2) = p1, p2
    expected = Rx(-t2) @ Ry(a1 - a2) @ Rx(t1)
    np.testing.assert_allclose(relative_rotation(a1, t1, a2, t2), expected, atol=1e-12)


@settings(deadline=None)
@given(pan_tilt(max_tilt_deg=89))
def test_pan_tilt_from_direction_inverts_head(pose):
    pan, tilt = pose
    d = base_from_camera(pan, tilt) @ [0, 0, 1]
    p, t = pan_tilt_from_direction(d)
    assert abs(wrap_deg(np.degrees(p - pan))) < 1e-9
    assert abs(t - tilt) < 1e-9


@settings(deadline=None)
@given(rotations())
def test_rotvec_round_trip_and_nearest(R):
    np.testing.assert_allclose(rotation_from_rotvec(rotvec_from_rotation(R)), R, atol=1e-10)
    noisy = R + 1e-3 * np.arange(9).reshape(3, 3) / 9
    Rn = nearest_rotation(noisy)
    np.testing.assert_allclose(Rn @ Rn.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(Rn) > 0


def test_nearest_rotation_of_reflection_is_proper():
    M = np.diag([1.0, 1.0, -1.0])
    Rn = nearest_rotation(M)
    np.testing.assert_allclose(Rn @ Rn.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(Rn) == pytest.approx(1.0, abs=1e-12)
    # the nearest proper rotation: ||R - M||_F^2 = 6 - 2 tr(R^T M) >= 6 - 2 (1 + 1 - 1) = 4
    assert np.linalg.norm(Rn - M) == pytest.approx(2.0, abs=1e-12)


def test_wrap_deg_half_open():
    np.testing.assert_allclose(wrap_deg([180, -180, 190, -190, 540]), [180, 180, -170, 170, 180])


def test_vectorized_shapes():
    a = np.linspace(-1, 1, 7)
    assert Rx(a).shape == (7, 3, 3)
    assert base_from_camera(a, a).shape == (7, 3, 3)
    assert rotation_from_rotvec(np.zeros((4, 3))).shape == (4, 3, 3)
