"""ptzcal.geometry.head: the head with errors and its inverse (pose from an optical-axis direction)."""

from __future__ import annotations

import numpy as np
import pytest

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


# ------------------------------------------------------------------ head readings of a camera-to-base rotation
from ptzcal.geometry.head import (  # noqa: E402 - the section's own imports
    head_error_motion,
    head_readings,
    head_readings_jacobian,
    is_ideal_head,
    readings_covariance,
    readings_from_ideal_angles,
)
from ptzcal.geometry.rotations import Rz, base_from_camera, rotation_from_rotvec  # noqa: E402

ERRORS = (np.radians(0.3), np.radians(-0.2))


def test_head_readings_invert_the_head_rotation_with_a_left_over_roll():
    rng = np.random.default_rng(11)
    pan, tilt, roll = rng.uniform(-3.1, 3.1, 500), rng.uniform(-1.5, 1.5, 500), rng.uniform(-0.1, 0.1, 500)
    B = head_rotation(pan, tilt, *ERRORS) @ Rz(roll)
    p, t, r = head_readings(B, ERRORS)
    assert np.abs(np.angle(np.exp(1j * (p - pan)))).max() < 1e-12
    assert np.abs(t - tilt).max() < 1e-12 and np.abs(r - roll).max() < 1e-12


def test_head_readings_of_a_rotation_the_head_cannot_take_say_how_far_off_they_are():
    """With a tilt-axis error of 0.3 deg the optical axis cannot point within 0.3 deg of the pan axis: B = Ry(0.4)
    Rx(89.8 / 89.9 / 90 deg) all got the readings (-67.08, 90, -89.8) and missed B by 0.1 / 0.2 / 0.3 deg with
    no sign of it. Now a warning gives the count and the miss, which is what the readings' rotation misses by;
    rotations the head takes, up to within 1e-9 of tilt +-90 deg, are not warned about."""
    import re
    import warnings

    from ptzcal.errors import PtzcalWarning
    from ptzcal.geometry.head import unreachable_miss
    from ptzcal.geometry.rotations import Rx, Ry

    B = np.stack([Ry(0.4) @ Rx(np.radians(t)) for t in (89.8, 89.9, 90.0, 45.0)])
    with pytest.warns(PtzcalWarning, match=re.escape("3 of 4 rotation(s) point closer to the pan axis than the head "
                                                     "can") + ".*up to 0.3 deg off"):
        p, t, _ = head_readings(B, ERRORS)
    axis = head_rotation(p, t, *ERRORS)[:, :, 2]
    miss = np.degrees(np.arccos(np.clip(np.einsum("ni,ni->n", axis, B[:, :, 2]), -1, 1)))
    assert np.allclose(miss[:3], [0.1, 0.2, 0.3], atol=1e-6)
    assert np.allclose(np.degrees(unreachable_miss(B, ERRORS[0])), [0.1, 0.2, 0.3, 0.0], atol=1e-9)
    rng = np.random.default_rng(5)
    tilt = np.where(rng.random(2000) < 0.5, 1.0, -1.0) * (np.pi / 2 - rng.uniform(0, 1e-9, 2000))
    reachable = head_rotation(rng.uniform(-3.1, 3.1, 2000), tilt, np.radians(2.0), np.radians(-1.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        head_readings(reachable, (np.radians(2.0), np.radians(-1.0)))


def test_head_readings_of_the_ideal_head_are_the_ideal_decomposition():
    rng = np.random.default_rng(12)
    pan, tilt, roll = rng.uniform(-3.1, 3.1, 200), rng.uniform(-1.5, 1.5, 200), rng.uniform(-3, 3, 200)
    p, t, r = head_readings(base_from_camera(pan, tilt, roll))
    assert np.allclose([p, t, r], [pan, tilt, roll], rtol=0, atol=1e-12)
    assert is_ideal_head((0.0, 0.0)) and not is_ideal_head((0.0, -1e-12)) and not is_ideal_head((1e-12, 0.0))


def test_sign_ideal_reading_of_a_head_with_positive_tilt_axis_error_looking_down_is_left():
    # the real head at readings (0, -30 deg) with delta > 0 looks left of pan 0 (docs/conventions.md): read as an
    # ideal head its pan is negative, read with its errors it is the reading, 0
    B = head_rotation(0.0, np.radians(-30.0), np.radians(0.3), 0.0)
    assert head_readings(B)[0] < -np.radians(0.1)
    assert abs(head_readings(B, (np.radians(0.3), 0.0))[0]) < 1e-15


def test_sign_positive_base_roll_is_an_ideal_roll_that_the_readings_take_away():
    B = head_rotation(0.2, 0.3, 0.0, np.radians(0.5))
    assert np.isclose(head_readings(B)[2], np.radians(0.5))  # the camera's x axis turned towards its y axis
    assert abs(head_readings(B, (0.0, np.radians(0.5)))[2]) < 1e-15


def test_sign_left_over_roll_turns_the_camera_x_axis_towards_its_y_axis():
    B = head_rotation(0.2, 0.3, *ERRORS) @ Rz(0.01)
    x_cam_in_base, y_cam_in_base = B[:, 0], B[:, 1]
    nominal = head_rotation(0.2, 0.3, *ERRORS)
    assert x_cam_in_base @ nominal[:, 1] > 0 and y_cam_in_base @ nominal[:, 0] < 0
    assert np.isclose(head_readings(B, ERRORS)[2], 0.01)


def test_head_readings_jacobian_matches_finite_differences():
    rng = np.random.default_rng(13)
    pan, tilt = rng.uniform(-3, 3, 20), rng.uniform(-1.3, 1.3, 20)
    B = head_rotation(pan, tilt, *ERRORS) @ Rz(rng.uniform(-0.05, 0.05, 20))
    a, J = head_readings_jacobian(B, ERRORS)
    h = 1e-6
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        up, down = (np.stack(head_readings(rotation_from_rotvec(s * e) @ B, ERRORS), axis=-1) for s in (1, -1))
        assert np.allclose((up - down) / (2 * h), J[:, :, k], atol=1e-7)
    for k in range(2):
        step = np.zeros(2)
        step[k] = h
        up, down = (np.stack(head_readings(B, tuple(np.add(ERRORS, s * step))), axis=-1) for s in (1, -1))
        assert np.allclose((up - down) / (2 * h), J[:, :, 3 + k], atol=1e-7)
    assert np.allclose(a, np.stack(head_readings(B, ERRORS), axis=-1), rtol=0, atol=0)


def test_head_readings_jacobian_is_nan_where_pan_and_roll_share_an_axis():
    _, J = head_readings_jacobian(head_rotation(0.3, np.pi / 2, 0.0, 0.0))
    assert np.isnan(J[0, :, :3]).all()


def test_tracked_readings_do_not_move_with_the_head_errors_at_the_start_frame():
    start = (0.2, np.radians(35.0))
    _, J = head_readings_jacobian(head_rotation(*start, *ERRORS), ERRORS)
    total = J[:, :, :3] @ head_error_motion(*start, ERRORS) + J[:, :, 3:]
    assert np.abs(total).max() < 1e-12


def test_readings_covariance_of_the_head_errors_matches_monte_carlo():
    # frames tracked from a start frame at known readings: Q_k measured exactly, the head errors uncertain
    rng = np.random.default_rng(14)
    start, se = (0.1, np.radians(35.0)), np.radians([0.05, 0.08])
    Q = np.swapaxes(head_rotation(0.1, np.radians(35.0), *ERRORS), -1, -2) @ head_rotation(
        np.radians([10.0, 40.0, -60.0]), np.radians([35.0, 20.0, 50.0]), *ERRORS)
    draws = ERRORS + rng.normal(size=(4000, 2)) * se
    readings = np.stack([np.stack(head_readings(head_rotation(*start, *d) @ Q, tuple(d)), axis=-1)
                         for d in draws])                                    # (4000, 3 frames, 3)
    B = head_rotation(*start, *ERRORS) @ Q
    _, J = head_readings_jacobian(B, ERRORS)
    cov = readings_covariance(J, np.zeros((3, 3, 3)), *start, ERRORS, tuple(se))
    sd_mc, sd = readings.std(axis=0), np.sqrt(np.diagonal(cov, axis1=1, axis2=2))
    assert sd.max() > np.radians(0.02)                          # the errors move tracked readings
    assert np.allclose(sd_mc, sd, rtol=0.06, atol=1e-9)


def _ideal_view(pan, tilt, tilt1, errors):
    """The ideal head's absolute angles of the real head's image at readings (pan, tilt), posed relative to a first
    image at readings (0, tilt1): ``Rx(tilt1) B1^T B``."""
    B1 = head_rotation(0.0, tilt1, *errors)
    return np.array(head_readings(base_from_camera(0.0, tilt1) @ B1.T @ head_rotation(pan, tilt, *errors)))


@pytest.mark.parametrize("errors", [(np.radians(0.3), 0.0), (0.0, np.radians(0.3))])
def test_sign_a_real_pan_right_at_positive_tilt_reads_as_an_ideal_pan_that_also_tilted_up(errors):
    # a tilt-axis error delta > 0, or a base roll rho > 0 (by cos tilt), tilts the pan axis seen from the first
    # image: panning right at 35 deg up the ideal head sees the camera tilt up by (delta + rho cos tilt) sin(pan)
    tilt1 = np.radians(35.0)
    ideal = _ideal_view(np.radians(30.0), tilt1, tilt1, errors)
    lean = (errors[0] + errors[1] * np.cos(tilt1)) * np.sin(np.radians(30.0))
    assert ideal[1] - tilt1 == pytest.approx(lean, rel=0.02) and lean > 0
    a, _, _ = readings_from_ideal_angles(*ideal[:, None], tilt1, errors)
    assert np.allclose(a[0], [np.radians(30.0), 0.0, 0.0], rtol=0, atol=1e-12)


def test_readings_from_ideal_angles_jacobians_match_finite_differences():
    tilt1 = np.radians(35.0)
    ideal = np.stack([_ideal_view(np.radians(p), np.radians(t), tilt1, ERRORS) for p, t in ((20, 38), (-40, 30))], 1)
    a, J_angles, J_errors = readings_from_ideal_angles(*ideal, tilt1, ERRORS)
    h = 1e-6
    for k in range(3):
        step = np.zeros((3, 1))
        step[k] = h
        up, down = (readings_from_ideal_angles(*(ideal + s * step), tilt1, ERRORS)[0] for s in (1, -1))
        assert np.allclose((up - down) / (2 * h), J_angles[:, :, k], atol=1e-7)
    for k in range(2):
        step = np.zeros(2)
        step[k] = h
        up, down = (readings_from_ideal_angles(*ideal, tilt1, tuple(np.add(ERRORS, s * step)))[0] for s in (1, -1))
        assert np.allclose((up - down) / (2 * h), J_errors[:, :, k], atol=1e-7)
    assert np.abs(J_errors).max() > 0.1  # 20-40 deg from the first image the head errors move the readings
