"""ptzcal.tracking on a head with its own errors (tilt-axis error 0.3 deg, base roll -0.2 deg) panning 30 deg at 35 deg
of tilt, rendered from a real photograph: with the errors the angles are the head's readings; read as an ideal head's
they drift off in tilt by about (tilt-axis error + base roll x cos(tilt)) x sin(pan travel)."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.geometry.head import head_rotation
from ptzcal.synth.video import SphereTexture
from ptzcal.tracking import track
from tests.conftest import data_path

ERRORS = (float(np.radians(0.3)), float(np.radians(-0.2)))
ERROR_SE = (float(np.radians(0.012)), float(np.radians(0.011)))
F0, SIZE, N = 420.0, (480, 270), 60


def head_sweep():
    """Readings (pan 5 -> 35 deg, tilt 35 +- 2 deg) of N frames."""
    k = np.arange(N)
    return 5.0 + 30.0 * (1 - np.cos(np.pi * k / (N - 1))) / 2, 35.0 + 2.0 * np.sin(2 * np.pi * k / (N - 1))


def render_head_sweep(errors=ERRORS):
    """The frames of :func:`head_sweep` seen through the head with ``errors``: ``B = Ry(pan) Rz(δ) Rx(tilt) Rz(ρ)``."""
    import cv2

    photo = cv2.imread(str(data_path("sf-pair", "San_Francisco_2315.jpg")))
    pan, tilt = head_sweep()
    tex = SphereTexture(photo, np.degrees(1 / F0), float(pan.mean()), float(tilt.mean()))
    B = head_rotation(np.radians(pan), np.radians(tilt), *errors)
    return [tex.render(b, F0, SIZE) for b in B]


@pytest.fixture(scope="module")
def frames():
    return render_head_sweep()


def _off(results):
    pan, tilt = head_sweep()
    return (np.array([r.pan_deg for r in results]) - pan, np.array([r.tilt_deg for r in results]) - tilt,
            np.array([r.roll_deg for r in results]))


def test_track_with_the_head_errors_reports_the_head_readings(frames):
    pan, tilt = head_sweep()
    ideal = _off(list(track(frames, focal_px=F0, start_pan_deg=pan[0], start_tilt_deg=tilt[0])))
    real = _off(list(track(frames, focal_px=F0, start_pan_deg=pan[0], start_tilt_deg=tilt[0], head_errors=ERRORS)))
    # the ideal head's tilt is off by (0.3 - 0.2 cos 35) sin(30) = 0.068 deg at the end of the pan
    drift = np.degrees((ERRORS[0] + ERRORS[1] * np.cos(np.radians(35.0))) * np.sin(np.radians(pan - pan[0])))
    assert np.abs(ideal[1]).max() > 0.06 and np.abs(ideal[1] - drift).max() < 0.01
    # the head's readings: within 0.01 deg (the tracker's own error on these frames), no roll left over
    assert np.abs(real[0]).max() < 0.01 and np.abs(real[1]).max() < 0.01, (np.abs(real[0]).max(), np.abs(real[1]).max())
    assert np.abs(real[2]).max() < 0.03


def test_the_start_frame_is_the_real_heads_rotation_at_the_readings(frames):
    pan, tilt = head_sweep()
    out = next(iter(track(frames[:1], focal_px=F0, start_pan_deg=pan[0], start_tilt_deg=tilt[0], head_errors=ERRORS)))
    assert (out.pan_deg, out.tilt_deg, out.roll_deg) == pytest.approx((pan[0], tilt[0], 0.0), abs=1e-12)


def test_the_head_errors_standard_errors_widen_the_angles_but_not_at_the_start(frames):
    pan, tilt = head_sweep()
    start = dict(focal_px=F0, start_pan_deg=pan[0], start_tilt_deg=tilt[0], head_errors=ERRORS)
    plain = list(track(frames, **start))
    wide = list(track(frames, **start, head_error_se=ERROR_SE))
    assert max(wide[0].pan_se_deg, wide[0].tilt_se_deg, wide[0].roll_se_deg) < 1e-12 and plain[0].tilt_se_deg == 0
    # 30 deg of pan moves the tilt by (se_delta, se_rho cos 35) x sin 30, 0.0075 deg, against the tracker's 0.001
    expected = np.hypot(0.012, 0.011 * np.cos(np.radians(35.0))) * np.sin(np.radians(30.0))
    assert wide[-1].tilt_se_deg == pytest.approx(np.hypot(plain[-1].tilt_se_deg, expected), rel=0.05)
    assert wide[-1].roll_se_deg > plain[-1].roll_se_deg and wide[-1].pan_se_deg > plain[-1].pan_se_deg


def test_each_frame_carries_the_rotation_its_readings_come_from_and_the_overlay_draws_it(frames):
    import dataclasses

    from ptzcal.geometry.rotations import Rz
    from ptzcal.track_draw import draw_overlay

    pan, tilt = head_sweep()
    r = list(track(frames[:20], focal_px=F0, start_pan_deg=pan[0], start_tilt_deg=tilt[0], head_errors=ERRORS))[-1]
    B = head_rotation(np.radians(r.pan_deg), np.radians(r.tilt_deg), *ERRORS) @ Rz(np.radians(r.roll_deg))
    assert np.allclose(r.base_from_camera, B, rtol=0, atol=1e-12)
    # the grid is projected from the estimate itself, not from an ideal head at the readings (0.3 deg off)
    c = ((SIZE[0] - 1) / 2, (SIZE[1] - 1) / 2)
    drawn = draw_overlay(frames[19], r, c)
    ideal = draw_overlay(frames[19], dataclasses.replace(r, base_from_camera=None), c)
    assert (drawn != ideal).any(axis=2).sum() > 100


def test_the_overlay_grid_is_the_real_heads_reading_lines():
    """With a tilt-axis error the line where the head reads pan 10 is not the base's azimuth 10 line (about
    atan(sin δ tan t) apart): the grid drawn is the head's, so the optical axes of readings (10, 36..44) all fall on
    drawn pixels, and the ideal head's grid misses them (δ = 2 deg here to make it several pixels)."""
    import dataclasses

    from ptzcal.track_draw import draw_overlay
    from ptzcal.tracking import FrameResult

    errors = (np.radians(2.0), np.radians(-1.0))
    B = head_rotation(np.radians(10.0), np.radians(40.0), *errors)
    r = FrameResult(0, 0.0, 10.0, 40.0, 0.0, F0, 0, 0, 0, 0, 100, 0.2, "tracked", 0, None, B, errors)
    c = (240.0, 135.0)
    black = np.zeros((SIZE[1], SIZE[0]), np.uint8)
    t = np.radians([36.0, 37.0, 38.0, 39.0, 41.0, 42.0, 43.0, 44.0])           # off the tilt lines (every 5 deg)
    rays = head_rotation(np.radians(10.0), t, *errors)[..., :, 2] @ B           # camera-frame rays B^T d
    px = np.rint(rays[:, :2] / rays[:, 2:] * F0 + c).astype(int)
    for drawn, hit in ((draw_overlay(black, r, c), True),
                       (draw_overlay(black, dataclasses.replace(r, head_errors=(0.0, 0.0)), c), False)):
        lit = drawn[px[:, 1], px[:, 0]].max(axis=1) > 100
        assert lit.all() if hit else not lit.any(), (hit, lit)


def _rms_z(results, truth):
    e = np.array([[r.pan_deg, r.tilt_deg, r.roll_deg] for r in results]) - truth
    s = np.array([[r.pan_se_deg, r.tilt_se_deg, r.roll_se_deg] for r in results])
    return np.sqrt(np.mean((e[1:] / s[1:]) ** 2, axis=0))


def test_the_readings_standard_errors_are_the_rotations_carried_through_the_jacobian(frames):
    """Errors against standard errors of the head's readings on this render (pan, tilt, roll RMS z 1.40 / 0.73 /
    1.38): the same frames read as an ideal head, against that reading's own exact truth (the ideal readings of
    the true rotations relative to the start), give the same z within 3 % (1.41 / 0.73 / 1.39): the conversion
    carries the tracker's rotation SEs exactly, and what is above 1 is the tracker's own on this render (the ideal
    head's render of the same sweep: 0.51 / 0.73 / 1.00). A wrong Jacobian (say, ideal-head SEs for the readings)
    or a dropped covariance would break the match."""
    from ptzcal.geometry.head import head_readings

    pan, tilt = head_sweep()
    real = list(track(frames, focal_px=F0, start_pan_deg=pan[0], start_tilt_deg=tilt[0], head_errors=ERRORS))
    ideal = list(track(frames, focal_px=F0, start_pan_deg=pan[0], start_tilt_deg=tilt[0]))
    B = head_rotation(np.radians(pan), np.radians(tilt), *ERRORS)
    B_ideal = head_rotation(np.radians(pan[0]), np.radians(tilt[0])) @ B[0].T @ B  # the ideal tracker's rotations
    z_real = _rms_z(real, np.column_stack([pan, tilt, np.zeros(N)]))
    z_ideal = _rms_z(ideal, np.degrees(np.column_stack(head_readings(B_ideal))))
    assert np.allclose(z_real, z_ideal, rtol=0.03), (z_real, z_ideal)
    assert np.all((z_real > 0.4) & (z_real < 1.6)), z_real
