"""The pure-rotation model and its fits on synthetic matches from a known K and rotation (fast)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptzcal.errors import DegenerateDataError, EstimationError, InputError
from ptzcal.geometry.camera import Intrinsics
from ptzcal.geometry.homography import rotation_homography, transfer
from ptzcal.geometry.rotation_fit import (
    fit_rotation,
    fit_rotations,
    head_angles_from_rotation,
    pairwise_consistency,
)
from ptzcal.geometry.rotations import base_from_camera, relative_rotation

W, H = 1280, 960
CAM = Intrinsics.from_focal(1100.0, W, H)
NOISE = 0.3


def pose_rotation(pan_deg, tilt_deg, roll_deg, tilt1_deg):
    B = base_from_camera(np.radians([0.0, pan_deg]), np.radians([tilt1_deg, tilt1_deg + tilt_deg]),
                         np.radians([0, roll_deg]))
    return B[1].T @ B[0]


def matches(rng, R, cam=CAM, n=300, noise=NOISE, outliers=0.05):
    """Pixels of image 1 whose image-2 position stays inside the frame, with noise and gross outliers."""
    x1 = rng.uniform([0, 0], [W, H], (4 * n, 2))
    x2 = transfer(rotation_homography(cam.K, R), x1)
    ray = (R @ np.linalg.solve(cam.K, np.c_[x1, np.ones(len(x1))].T)).T
    inside = (x2[:, 0] > 0) & (x2[:, 0] < W) & (x2[:, 1] > 0) & (x2[:, 1] < H) & (ray[:, 2] > 0)
    x1, x2 = x1[inside][:n], x2[inside][:n]
    x2 = x2 + rng.normal(0, noise, x2.shape)
    k = int(outliers * len(x1))
    x2[:k] += rng.uniform(-80, 80, (k, 2))
    return x1, x2


MODELS = {"pan": (1, 0, 0), "pan-tilt": (1, 0.6, 0), "full": (1, 0.6, 0.3)}


@pytest.mark.parametrize("model", list(MODELS))
@pytest.mark.parametrize("size_deg", [0.1, -0.1, 30.0, -30.0])
@pytest.mark.parametrize("tilt1_deg", [0.0, 20.0])
def test_known_K_recovers_angles(rng, model, size_deg, tilt1_deg):
    a, b, c = MODELS[model]
    cam = CAM if abs(size_deg) < 1 else Intrinsics.from_focal(600.0, W, H)  # wide lens keeps 30 deg overlapping
    truth = np.array([a, b, c]) * size_deg
    R = pose_rotation(*truth, tilt1_deg)
    x1, x2 = matches(rng, R, cam)
    fit = fit_rotation(x1, x2, cam, motion=model, tilt1=np.radians(tilt1_deg))
    got = np.degrees([fit.pan, fit.tilt, fit.roll])
    se = np.degrees([fit.images[1].pan_se, fit.images[1].tilt_se or 0, fit.images[1].roll_se or 0])
    k = {"pan": 1, "pan-tilt": 2, "full": 3}[model]
    # within 5 standard errors and within the benchmark's 0.01 deg target
    assert np.all(np.abs(got[:k] - truth[:k]) <= 5 * se[:k] + 1e-9), (got, truth, se)
    assert np.all(np.abs(got - truth) < 0.01)
    assert fit.pure_rotation and abs(fit.rms_px - NOISE * np.sqrt(2)) < 0.1


@pytest.mark.parametrize("model", ["pan-tilt", "full"])
@pytest.mark.parametrize("sign", [1, -1])
def test_focal_self_calibration(rng, model, sign):
    truth = np.array([20.0, 8.0, 3.0 if model == "full" else 0.0]) * sign
    R = pose_rotation(*truth, 10.0)
    x1, x2 = matches(rng, R)
    fit = fit_rotation(x1, x2, None, image_size=(W, H), motion=model, tilt1=np.radians(10))
    f_se = fit.standard_errors["focal_px"]
    assert fit.focal_estimated
    assert abs(fit.focal_px - 1100.0) <= 5 * f_se and f_se < 5.0
    assert abs(fit.pan_deg - truth[0]) < 0.02 and abs(fit.tilt_deg - truth[1]) < 0.02


def test_sign_pan_right_is_positive(rng):
    # scene moves left in the image when the camera turns right
    # (near the centre a small pan is a shift: the scene moves left when the camera turns right)
    x1 = rng.uniform([560, 400], [720, 560], (50, 2))
    x2 = x1 - [20.0, 0.0]
    fit = fit_rotation(x1, x2, CAM, motion="pan")
    assert fit.pan_deg > 0 and abs(fit.pan_deg - np.degrees(np.arctan(20 / 1100))) < 0.02


def test_sign_tilt_up_is_positive(rng):
    x1 = rng.uniform([560, 400], [720, 560], (50, 2))
    x2 = x1 + [0.0, 20.0]  # scene moves down when the camera turns up
    fit = fit_rotation(x1, x2, CAM, motion="pan-tilt")
    assert fit.tilt_deg > 0 and abs(fit.tilt_deg - np.degrees(np.arctan(20 / 1100))) < 0.02
    assert abs(fit.pan_deg) < 0.01


def test_sign_roll_clockwise_is_positive(rng):
    # camera x axis turns towards y (clockwise from behind): the scene turns counterclockwise in the image
    R = pose_rotation(0, 0, 2.0, 0)
    x1, x2 = matches(rng, R, outliers=0)
    c = np.array([CAM.ox, CAM.oy])
    d1, d2 = x1 - c, x2 - c
    turn = np.median(np.arctan2(d2[:, 1], d2[:, 0]) - np.arctan2(d1[:, 1], d1[:, 0]))
    assert turn < 0  # v points down, so a negative angle is counterclockwise on screen
    assert abs(fit_rotation(x1, x2, CAM, motion="full").roll_deg - 2.0) < 0.01


@settings(deadline=None)
@given(st.floats(-170, 170), st.floats(-55, 55), st.floats(-60, 60), st.floats(-30, 30))
def test_head_angles_invert_base_from_camera(pan, tilt, roll, tilt1):
    # defined for an absolute tilt inside (-90, 90) deg: |tilt1 + tilt| <= 85 here
    R = pose_rotation(pan, tilt, roll, tilt1)
    got = np.degrees(head_angles_from_rotation(R, np.radians(tilt1)))
    assert np.allclose(got, [pan, tilt, roll], atol=1e-7)


def test_pan_model_equals_relative_rotation():
    # the model composes relative_rotation numerically: no transcribed closed form
    R = pose_rotation(7.0, 0.0, 0.0, 15.0)
    ref = relative_rotation(0, np.radians(15), np.radians(7), np.radians(15))
    assert np.allclose(R, ref, atol=1e-14)


def test_identical_points_give_zero(rng):
    x = rng.uniform([0, 0], [W, H], (100, 2))
    fit = fit_rotation(x, x.copy(), CAM)
    assert fit.pan_deg == pytest.approx(0, abs=1e-9) and fit.tilt_deg == pytest.approx(0, abs=1e-9)


def test_identical_points_cannot_self_calibrate(rng):
    x = rng.uniform([0, 0], [W, H], (100, 2))
    with pytest.raises(DegenerateDataError, match="focal length"):
        fit_rotation(x, x.copy(), None, image_size=(W, H))


def test_translating_camera_is_refused(rng):
    # a scene 3..6 m away, camera moves 0.5 m sideways and pans 5 deg: no rotation explains it
    X = np.c_[rng.uniform(-3, 3, (300, 2)), rng.uniform(3, 6, 300)]
    R = relative_rotation(0, 0, np.radians(5), 0)
    p1 = (CAM.K @ X.T).T
    X2 = (R @ (X - [0.5, 0, 0]).T).T
    p2 = (CAM.K @ X2.T).T
    x1, x2 = p1[:, :2] / p1[:, 2:], p2[:, :2] / p2[:, 2:]
    with pytest.raises(EstimationError, match=r"rotation model leaves .* px RMS.*camera moved"):
        fit_rotation(x1, x2, CAM)


def test_bad_input():
    x = np.zeros((5, 2))
    with pytest.raises(EstimationError, match="too few matches: 5"):
        fit_rotation(x, x, CAM)
    with pytest.raises(InputError, match=r"shape \(N, 2\)"):
        fit_rotation(np.zeros((10, 3)), np.zeros((10, 3)), CAM)
    with pytest.raises(InputError, match="motion must be one of"):
        fit_rotation(np.zeros((10, 2)), np.zeros((10, 2)), CAM, motion="tilt")
    with pytest.raises(InputError, match="image_size"):
        fit_rotation(np.zeros((10, 2)), np.zeros((10, 2)), None)


def three_views(rng, cam, poses, tilt1=0.0):
    """Matches between every pair of three images with absolute head poses (deg) ``poses``."""
    B = base_from_camera(*np.radians(np.array(poses).T))
    pairs = []
    for i, j in [(0, 1), (1, 2), (0, 2)]:
        x1, x2 = matches(rng, B[j].T @ B[i], cam, n=250)
        pairs.append((i, j, x1, x2))
    return pairs, B


def test_three_images_joint_with_principal_point(rng):
    cam = Intrinsics(fx=900, fy=900, ox=660, oy=455, image_width=W, image_height=H)
    pairs, B = three_views(rng, cam, [(0, 0, 0), (15, 5, 1), (8, 15, -1)])
    fit = fit_rotations(pairs, 3, None, image_size=(W, H), motion="full", estimate_center=True)
    se = fit.standard_errors
    assert abs(fit.focal_px - 900) <= 5 * se["focal_px"]
    assert abs(fit.intrinsics.ox - 660) <= 5 * se["ox"] and abs(fit.intrinsics.oy - 455) <= 5 * se["oy"]
    assert abs(fit.images[2].pan - np.radians(8)) < np.radians(0.02)
    d = fit.as_dict()
    assert d["principal_point"] == [fit.intrinsics.ox, fit.intrinsics.oy] and len(d["images"]) == 2


def test_single_axis_principal_point_is_degenerate(rng):
    pairs, _ = three_views(rng, CAM, [(0, 0, 0), (10, 0, 0), (20, 0, 0)])
    with pytest.raises(DegenerateDataError, match="one axis"):
        fit_rotations(pairs, 3, None, image_size=(W, H), motion="pan-tilt", estimate_center=True)
    with pytest.raises(DegenerateDataError, match="principal point"):
        fit_rotations(pairs[:1], 2, None, image_size=(W, H), estimate_center=True)


def test_pairwise_consistency_within_standard_error(rng):
    pairs, _ = three_views(rng, CAM, [(0, 0, 0), (12, 3, 0), (22, 6, 0)])
    fits = [fit_rotation(p1, p2, CAM, tilt1=np.radians(t)) for (_, _, p1, p2), t in zip(pairs, [0, 3, 0], strict=True)]
    angle, se = pairwise_consistency(*fits)
    assert 0 < se < np.radians(0.01)
    assert angle <= 3 * se


@pytest.mark.parametrize("pan_deg", [0.1, 5.0])
def test_standard_errors_match_the_monte_carlo_scatter(rng, pan_deg):
    # with independent Gaussian pixel noise in BOTH images, (estimate - truth) / reported SE must have unit scatter:
    # sigma^2 (J^T J)^-1 from the trimmed linear polish is the right covariance (60 trials: std within +-30 %)
    R = relative_rotation(0.0, 0.0, np.radians(pan_deg), np.radians(0.5 * pan_deg))
    z, f_se = [], []
    for _ in range(60):
        x1, x2 = matches(rng, R, n=200, noise=0.0, outliers=0.0)
        x1 = x1 + rng.normal(0, 0.2, x1.shape)
        x2 = x2 + rng.normal(0, 0.2, x2.shape)
        fit = fit_rotation(x1, x2, None, image_size=(W, H), systematic_px=0.0)
        im = fit.images[1]
        f_se.append(fit.standard_errors["focal_px"])
        z.append([(fit.focal_px - 1100.0) / f_se[-1], (fit.pan_deg - pan_deg) / np.degrees(im.pan_se),
                  (fit.tilt_deg - 0.5 * pan_deg) / np.degrees(im.tilt_se)])
    scatter = np.std(z, axis=0)
    assert np.all((scatter > 0.7) & (scatter < 1.3)), scatter
    # a 0.1 deg turn barely observes the focal length: its standard error must be large there
    # (about 1/50 of the turn: the SE scales as 1 / angle)
    assert (np.median(f_se) > 30.0) if pan_deg < 1 else (np.median(f_se) < 2.0), np.median(f_se)


def test_systematic_floor_matches_the_scatter_of_smooth_error_fields(rng):
    # matches displaced by random smooth (degree-2) fields of RMS 0.05 px, almost no independent noise: the
    # reported standard errors with systematic_px=0.05 must match the scatter, and without it be far too small
    R = relative_rotation(0.0, 0.0, np.radians(2.0), np.radians(1.0))
    z, z_iid = [], []
    for _ in range(60):
        x1, x2 = matches(rng, R, n=200, noise=0.002, outliers=0.0)
        c = (x2 - x2.mean(0)) / x2.std(0)
        mono = np.stack([c[:, 0] ** i * c[:, 1] ** j for i in range(3) for j in range(3 - i)], axis=1)
        field = mono @ rng.normal(size=(6, 2))
        x2 = x2 + field * 0.05 / np.sqrt(np.mean(np.sum(field ** 2, axis=1)))
        fit = fit_rotation(x1, x2, None, image_size=(W, H), systematic_px=0.05)
        iid = fit_rotation(x1, x2, None, image_size=(W, H), systematic_px=0.0, spatial_errors=False)
        z.append((fit.focal_px - 1100.0) / fit.standard_errors["focal_px"])
        z_iid.append((iid.focal_px - 1100.0) / iid.standard_errors["focal_px"])
    assert 0.6 < np.std(z) < 1.4, np.std(z)
    assert np.std(z_iid) > 5.0, np.std(z_iid)
    with pytest.raises(InputError, match="systematic_px"):
        fit_rotation(x1, x2, None, image_size=(W, H), systematic_px=-1.0)


def _pivot_matches(rng, n=120, pivot_m=0.3, depth_m=(0.2, 2.0), pan_deg=10.0):
    """Matches of a camera panning about a pivot ``pivot_m`` behind its optical centre, scene depths in depth_m."""
    depth = rng.uniform(*depth_m, n)
    x1 = rng.uniform([100, 100], [W - 100, H - 100], (n, 2))
    X = np.c_[(x1 - [CAM.ox, CAM.oy]) / CAM.fx * depth[:, None], depth]
    a = np.radians(pan_deg)
    R = np.array([[np.cos(a), 0, -np.sin(a)], [0, 1, 0], [np.sin(a), 0, np.cos(a)]])
    pivot = np.array([0.0, 0.0, -pivot_m])
    X2 = (X - pivot) @ R.T + pivot
    return x1, CAM.fx * X2[:, :2] / X2[:, 2:] + [CAM.ox, CAM.oy] + rng.normal(0, 0.2, (n, 2))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_parallax_of_a_close_scene_is_refused_not_a_wrong_angle(seed):
    x1, x2 = _pivot_matches(np.random.default_rng(seed))
    with pytest.raises(EstimationError, match=r"m\.txt: .*rotation model leaves.*too close"):
        fit_rotation(x1, x2, CAM, motion="pan", source="m.txt")
    # the same head with a distant scene: parallax below the threshold, the pan is right
    x1, x2 = _pivot_matches(np.random.default_rng(seed), depth_m=(50.0, 200.0))
    fit = fit_rotation(x1, x2, CAM, motion="pan")
    assert abs(fit.pan_deg - 10.0) < 0.05, fit.pan_deg


def test_wrong_matches_on_a_second_homography_elsewhere_are_outliers(rng):
    # repeated texture / a moving object: 35% of the matches agree on a shifted homography, but in a part of the
    # image of their own (the bottom), not among the rotation's matches: they are rejected as before
    R = relative_rotation(0.0, 0.0, np.radians(3.0), np.radians(1.0))
    x1, x2 = matches(rng, R, n=300, outliers=0.0)
    top = x1[:, 1] < 0.6 * H
    x1, x2 = x1[top], x2[top]
    y1 = rng.uniform([0, 0.65 * H], [W, H], (int(0.35 * len(x1) / 0.65), 2))
    y2 = transfer(rotation_homography(CAM.K, R), y1) + [70.0, 5.0] + rng.normal(0, NOISE, y1.shape)
    fit = fit_rotation(np.r_[x1, y1], np.r_[x2, y2], CAM)
    assert fit.inliers <= len(x1)
    assert abs(fit.pan_deg - 3.0) < 0.02 and abs(fit.tilt_deg - 1.0) < 0.02, (fit.pan_deg, fit.tilt_deg)


@pytest.mark.parametrize("off_px", [0.0, 0.3])
def test_matches_on_one_line_are_refused_as_degenerate(rng, off_px):
    R = relative_rotation(0.0, 0.0, np.radians(3.0), 0.0)
    u = np.linspace(50, W - 50, 80)
    x1 = np.c_[u, 0.4 * u + 100] + rng.normal(0, off_px, (80, 1)) * [-0.4, 1.0] / np.hypot(0.4, 1.0)
    x2 = transfer(rotation_homography(CAM.K, R), x1)
    for intrinsics, size in ((CAM, None), (None, (W, H))):
        with pytest.raises(DegenerateDataError, match=r"m\.txt: the 80 matches lie on one line in image 1"):
            fit_rotation(x1, x2, intrinsics, image_size=size, source="m.txt")
    # a single point repeated is degenerate too, and an image-2 line is named as image 2
    with pytest.raises(DegenerateDataError, match="on one line in image 1"):
        fit_rotation(np.tile(x1[:1], (20, 1)), x2[:20], CAM)
    with pytest.raises(DegenerateDataError, match="on one line in image 2"):
        fit_rotation(x1[:30] + np.arange(30)[:, None] ** 2 * [0.0, 0.5], x2[:30], CAM)


def test_two_depth_layers_are_refused_as_parallax(tmp_path):
    # the CLI's "scene too close to the pivot" matches (f = 300, 200x200): MAGSAC keeps one depth layer (25 of
    # 60) that a rotation fits well (pan 11.8 deg, truth 10); the rejected matches fit a second homography
    from tests.cli.bad_inputs import matches as cli_matches

    cli_matches(kind="close")(tmp_path)
    x = np.loadtxt(tmp_path / "m.txt", skiprows=1)
    with pytest.raises(EstimationError, match=r"two different homographies \(25 and 1\d matches.*too close"):
        fit_rotation(x[:, :2], x[:, 2:], Intrinsics.from_focal(300.0, 200, 200), motion="pan")


def test_an_absurd_systematic_floor_is_refused():
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 200, (30, 2))
    cam = Intrinsics(fx=300, fy=300, ox=99.5, oy=99.5, image_width=200, image_height=200)
    with pytest.raises(InputError, match="systematic_px must be at most 1e\\+06 px, got 1e\\+300"):
        fit_rotation(pts, pts + 1.0, cam, systematic_px=1e300)


@pytest.mark.parametrize("name", ["ptzcal.geometry.rotation_fit", "ptzcal.features"])
def test_docstring_examples_of_the_pan_modules(name):
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0


# ---- lens distortion in the intrinsics (issue 11 item 2)
def _distorted_pan_matches(rng, pan_deg=5.0, k1=-0.265, n=300):
    from ptzcal.geometry.rotation_fit import distorted_pixels

    cam = Intrinsics(fx=1000.0, fy=1000.0, ox=639.5, oy=479.5, image_width=W, image_height=H,
                     distortion_model="plumb_bob", distortion=(k1, 0.0, 0.0, 0.0, 0.0))
    ideal1 = rng.uniform([0, 0], [W, H], (4 * n, 2))
    ideal2 = transfer(rotation_homography(cam.K, relative_rotation(0, 0, np.radians(pan_deg), 0)), ideal1)
    seen1, seen2 = distorted_pixels(cam, ideal1), distorted_pixels(cam, ideal2)
    inside = np.all((seen1 >= 0) & (seen1 < [W, H]) & (seen2 >= 0) & (seen2 < [W, H]), axis=1)
    return cam, seen1[inside][:n], seen2[inside][:n]


def test_distortion_in_the_intrinsics_is_removed_before_the_fit(rng):
    # noise-free matches of a 5 deg pan seen through k1 = -0.265: refused as "the camera moved" when ignored
    cam, x1, x2 = _distorted_pan_matches(rng)
    for motion in ("pan-tilt", "full"):
        fit = fit_rotation(x1, x2, cam, motion=motion)
        assert abs(fit.pan_deg - 5.0) < 5e-7 and abs(fit.tilt_deg) < 5e-7 and fit.rms_px < 1e-5
        assert fit.intrinsics.distortion == cam.distortion and fit.undistorted_with == cam
    # the focal length self-calibrated from the undistorted matches
    fit = fit_rotation(x1, x2, cam, estimate_focal=True)
    assert abs(fit.focal_px - 1000.0) < 1e-3 and abs(fit.pan_deg - 5.0) < 5e-7


def test_residual_vectors_are_drawn_where_the_points_are_seen(rng):
    from ptzcal.features import residual_vectors

    cam, x1, x2 = _distorted_pan_matches(rng)
    x2 = x2 + rng.normal(0, 0.3, x2.shape)
    fit = fit_rotation(x1, x2, cam)
    p1, p2, res = residual_vectors(fit, 0)
    keep = fit.pairs[0].inlier
    np.testing.assert_allclose(p1, x1[keep], atol=1e-6)
    np.testing.assert_allclose(p2, x2[keep], atol=1e-6)
    # the prediction, distorted: the model's pixel of x1 in the distorted image 2
    from ptzcal.geometry.rotation_fit import distorted_pixels, undistorted_pixels

    H = rotation_homography(fit.intrinsics.K, fit.R12)
    expected = distorted_pixels(cam, transfer(H, undistorted_pixels(cam, x1[keep]))) - x2[keep]
    np.testing.assert_allclose(res, expected, atol=1e-6)


def test_intrinsics_for_another_image_size_are_refused(rng):
    from ptzcal.features import estimate_rotation
    from ptzcal.geometry.rotation_fit import IntrinsicsSizeError

    cam = Intrinsics(fx=800.0, fy=800.0, ox=399.5, oy=299.5, image_width=800, image_height=600)
    x = rng.uniform([0, 0], [400, 300], (50, 2))
    with pytest.raises(IntrinsicsSizeError, match="intrinsics are for 800x600 images, but the images are 400x300"):
        estimate_rotation(pts1=x, pts2=x + [3.0, 0.0], intrinsics=cam, image_size=(400, 300))
    with pytest.raises(IntrinsicsSizeError, match="800x600 images, but the images are 400x300"):
        fit_rotation(x, x + [3.0, 0.0], cam, image_size=(400, 300))


# ---- spatially correlated errors and coverage (issue 11 item 6)
def _clumped_matches(rng, R, n_clumps=24, per_clump=12, shared_px=0.3, noise_px=0.05, cam=CAM):
    """Matches bunched in small clumps, each clump displaced by one shared random offset (a parallax layer, a
    moving branch) plus a little independent noise: independent-error formulas count 12 points per clump."""
    centres = rng.uniform([60, 60], [W - 60, H - 60], (n_clumps, 2))
    x1 = (centres[:, None, :] + rng.normal(0, 8.0, (n_clumps, per_clump, 2))).reshape(-1, 2)
    x2 = transfer(rotation_homography(cam.K, R), x1)
    shared = np.repeat(rng.normal(0, shared_px, (n_clumps, 2)), per_clump, axis=0)
    return x1, x2 + shared + rng.normal(0, noise_px, x2.shape)


def test_standard_errors_stay_honest_when_errors_are_shared_within_image_cells(rng):
    # the cluster-robust errors over image cells match the scatter; independent-error ones are ~3x too small
    R = relative_rotation(0.0, 0.0, np.radians(4.0), np.radians(1.5))
    z, z_iid, factor = [], [], []
    for _ in range(40):
        x1, x2 = _clumped_matches(rng, R)
        fit = fit_rotation(x1, x2, None, image_size=(W, H))
        iid = fit_rotation(x1, x2, None, image_size=(W, H), spatial_errors=False)
        z.append([(fit.pan_deg - 4.0) / np.degrees(fit.images[1].pan_se),
                  (fit.focal_px - 1100.0) / fit.standard_errors["focal_px"]])
        z_iid.append([(iid.pan_deg - 4.0) / np.degrees(iid.images[1].pan_se),
                      (iid.focal_px - 1100.0) / iid.standard_errors["focal_px"]])
        factor.append(fit.standard_error_factor)
    scatter, scatter_iid = np.std(z, axis=0), np.std(z_iid, axis=0)
    assert np.all((scatter > 0.6) & (scatter < 1.5)), scatter
    assert np.all(scatter_iid > 2.0), scatter_iid
    assert np.median(factor) > 2.0


def test_independent_errors_are_not_inflated(rng):
    # spread matches with independent noise: the cluster-robust errors change little (no gross conservatism)
    R = relative_rotation(0.0, 0.0, np.radians(5.0), np.radians(2.0))
    factors = []
    for _ in range(20):
        x1, x2 = matches(rng, R, n=300, noise=0.2, outliers=0.0)
        factors.append(fit_rotation(x1, x2, None, image_size=(W, H)).standard_error_factor)
    assert np.median(factors) < 1.25 and max(factors) < 1.8, factors


def test_coverage_is_reported_and_poor_coverage_warns(rng):
    import warnings

    from ptzcal.errors import PtzcalWarning

    R = relative_rotation(0.0, 0.0, np.radians(3.0), 0.0)
    x1, x2 = matches(rng, R, n=300, noise=0.2, outliers=0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # spread matches: no warning
        fit = fit_rotation(x1, x2, CAM)
    assert fit.coverage["cells_fraction"] > 0.8 and fit.coverage["hull_fraction"] > 0.6
    d = fit.as_dict()
    assert d["inlier_coverage"] == fit.coverage and d["standard_error_factor"] == fit.standard_error_factor
    # every match on one "tree" in a corner of the image: reported, and a warning that says what to do
    tree = rng.uniform([900, 100], [1100, 400], (200, 2))
    with pytest.warns(PtzcalWarning, match=r"m\.txt: the inliers cover \d+% of the image's 8x8 cells and \d+% of its "
                                           r"area.*texture spread over the frame"):
        fit = fit_rotation(tree, transfer(rotation_homography(CAM.K, R), tree), CAM, source="m.txt")
    assert fit.coverage["cells_fraction"] == 8 / 64 and 0.04 < fit.coverage["hull_fraction"] < 200 * 300 / (W * H)
