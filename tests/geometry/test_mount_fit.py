"""Mount registration (ptzcal.geometry.mount_fit) against synthetic truth."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.errors import DegenerateDataError
from ptzcal.geometry.mount_fit import Cameras, fit_mount, mount_from_camera_matrix, rotation_error
from ptzcal.geometry.world import aim_at_world, project, world_from_camera
from ptzcal.synth.survey import SURVEY_CAMERA, SURVEY_MOUNT, survey_scene

CAM = SURVEY_CAMERA
TRUTH = SURVEY_MOUNT


def scene(rng, n_points=15, n_poses=8, cam=CAM, truth=TRUTH):
    """Surveyed points around the camera, each pose centred near one of them; every in-view point observed
    (:func:`ptzcal.synth.survey.survey_scene`, the benchmark's generator)."""
    s = survey_scene(rng, n_points, n_poses, camera=cam, mount=truth)
    return s.pan, s.tilt, s.pixels, s.world


def test_noise_free_registration_within_1mm_and_0p001deg(rng):
    pan, tilt, uv, X = scene(rng)
    fit = fit_mount(CAM, pan, tilt, uv, X)
    assert np.abs(fit.mount.position - TRUTH.position).max() < 1e-3
    assert np.degrees(rotation_error(fit.mount, TRUTH)) < 1e-3
    assert fit.inliers.all() and fit.rms_px < 1e-6


def test_mis_clicks_are_rejected(rng):
    pan, tilt, uv, X = scene(rng)
    uv = uv + rng.normal(0, 0.5, uv.shape)
    bad = rng.choice(len(uv), len(uv) // 5, replace=False)
    uv[bad] += rng.uniform(30, 200, (len(bad), 2)) * rng.choice([-1, 1], (len(bad), 2))
    fit = fit_mount(CAM, pan, tilt, uv, X)
    assert not fit.inliers[bad].any() and fit.inliers.sum() == len(uv) - len(bad)
    se = fit.standard_errors
    assert np.all(np.abs(fit.mount.position - TRUTH.position) < 3 * se[:3])
    assert np.hypot(*fit.residuals_px[bad].T).min() > 20


def test_one_pose_is_solvepnp_at_that_pose(rng):
    X = np.column_stack([rng.uniform(0, 30, 12), rng.uniform(20, 40, 12), rng.uniform(0, 4, 12)])
    pan0, tilt0 = aim_at_world(TRUTH, X.mean(axis=0, keepdims=True))
    p = project(CAM, TRUTH, pan0[0], tilt0[0], X)
    keep = p.in_view
    fit = fit_mount(CAM, pan0[0], tilt0[0], p.pixels[keep], X[keep])
    assert np.abs(fit.mount.position - TRUTH.position).max() < 1e-6


def test_zoom_groups_use_their_own_intrinsics(rng):
    wide = CAM
    tele = CAM.replace(fx=4000.0, fy=4000.0, distortion_model="none", distortion=())
    pan, tilt, uv, X = scene(rng, cam=wide)
    pan2, tilt2, uv2, X2 = scene(rng, cam=tele)
    group = np.r_[np.zeros(len(uv), int), np.ones(len(uv2), int)]
    cams = Cameras(cameras=(wide, tele), group=group)
    fit = fit_mount(None, np.r_[pan, pan2], np.r_[tilt, tilt2], np.vstack([uv, uv2]), np.vstack([X, X2]),
                    cameras=cams)
    assert np.abs(fit.mount.position - TRUTH.position).max() < 1e-6


def test_camera_matrix_at_a_known_pose():
    pan, tilt = np.radians(20.0), np.radians(-12.0)
    R = world_from_camera(TRUTH, pan, tilt).T
    m = mount_from_camera_matrix(R, TRUTH.position, pan, tilt)
    assert rotation_error(m, TRUTH) < 1e-12


def test_points_on_one_ray_are_degenerate(rng):
    d = np.array([0.3, 0.9, -0.2])
    X = TRUTH.position + np.outer(rng.uniform(5, 50, 10), d)
    pan, tilt = aim_at_world(TRUTH, X[:1])
    uv = project(CAM, TRUTH, pan[0], tilt[0], X).pixels
    with pytest.raises(DegenerateDataError):
        fit_mount(CAM, pan[0], tilt[0], uv, X)


def test_monte_carlo_errors_match_the_standard_errors_and_the_cramer_rao_bound():
    """0.5 px noise: errors within 3 SE, and the spread within 10 % of the Cramer-Rao bound (BENCHMARKS.md)."""
    rng = np.random.default_rng(7)
    pan, tilt, uv, X = scene(rng, n_points=10, n_poses=5)
    sigma = 0.5
    crb = np.sqrt(np.diag(fit_mount(CAM, pan, tilt, uv, X, sigma_px=sigma).mount.covariance))
    trials = 300
    est = np.empty((trials, 6))
    within = 0
    for k in range(trials):  # Monte Carlo trials
        noisy = uv + rng.normal(0, sigma, uv.shape)
        fit = fit_mount(CAM, pan, tilt, noisy, X, threshold_px=5.0)
        rv = fit.mount.world_from_base @ TRUTH.world_from_base.T  # rotation error in the base's axes
        from ptzcal.geometry.rotations import rotvec_from_rotation

        err = np.r_[fit.mount.position - TRUTH.position,
                    rotvec_from_rotation(TRUTH.world_from_base.T @ fit.mount.world_from_base)]
        del rv
        est[k] = err
        within += np.all(np.abs(err) <= 3 * fit.standard_errors)
    spread = est.std(axis=0)
    assert np.all(np.abs(spread / crb - 1) < 0.10), spread / crb
    assert within / trials > 0.95


def test_residual_jacobian_matches_central_differences(rng):
    from ptzcal.geometry.mount_fit import _residuals, residual_jacobian
    from ptzcal.geometry.rotations import base_from_camera

    pan, tilt, uv, X = scene(rng)
    cams = Cameras.single(CAM, len(uv))
    J = residual_jacobian(cams, TRUTH, np.zeros(6), np.swapaxes(base_from_camera(pan, tilt), -1, -2), X)
    num = np.empty_like(J)
    for k, h in enumerate([1e-5] * 3 + [1e-7] * 3):
        p = np.zeros(6)
        p[k] = h
        num[:, k] = (_residuals(cams, TRUTH.perturbed(p), pan, tilt, uv, X)
                     - _residuals(cams, TRUTH.perturbed(-p), pan, tilt, uv, X)).ravel() / (2 * h)
    assert np.allclose(J, num, rtol=1e-5, atol=1e-4 * np.abs(J).max())
