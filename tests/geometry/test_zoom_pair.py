"""ptzcal.geometry.zoom_pair and ptzcal.zoom_pan: rotations with a focal length per image, against synthetic truth."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.errors import DegenerateDataError, EstimationError, InputError
from ptzcal.geometry.rotation_fit import transfer
from ptzcal.geometry.rotations import relative_rotation
from ptzcal.geometry.zoom_pair import fit_zoom_rotations, focals_from_homography
from ptzcal.synth.sweep import HeadErrors, default_model, make_sweep
from ptzcal.zoom_pan import estimate_zoom_rotation, zoom_hint

W, H_ = 1280, 960


def _K(f, c):
    return np.array([[f, 0, c[0]], [0, f, c[1]], [0, 0, 1.0]])


def _pair(rng, f1, f2, pan_deg, tilt_deg, tilt1_deg=0.0, n=300, noise=0.3, c1=(639.5, 479.5), c2=(639.5, 479.5)):
    R = relative_rotation(0, np.radians(tilt1_deg), np.radians(pan_deg), np.radians(tilt1_deg + tilt_deg))
    H = _K(f2, c2) @ R @ np.linalg.inv(_K(f1, c1))
    x1 = rng.uniform([0, 0], [W, H_], (30 * n, 2))
    x2 = transfer(H, x1)
    ok = (x2[:, 0] > 0) & (x2[:, 0] < W) & (x2[:, 1] > 0) & (x2[:, 1] < H_)
    x1, x2 = x1[ok][:n], x2[ok][:n]
    return x1 + rng.normal(0, noise, x1.shape), x2 + rng.normal(0, noise, x2.shape), H


def test_closed_form_focals_and_the_role_of_H():
    c1, c2 = np.array([650.0, 470.0]), np.array([631.0, 488.0])
    for f1, f2, pan, tilt in [(1100, 3300, 2, -4), (3000, 1500, -5, 1), (800, 800, 10, 3)]:
        R = relative_rotation(0, np.radians(-5), np.radians(pan), np.radians(-5 + tilt))
        H = _K(f2, c2) @ R @ np.linalg.inv(_K(f1, c1))
        np.testing.assert_allclose(focals_from_homography(7.0 * H, c1, c2), [f1, f2], rtol=1e-9)
        # the other convention (H w2 H^T, i.e. H^T in place of H) is not this camera
        try:
            wrong = focals_from_homography(H.T, c1, c2)
        except EstimationError:
            continue
        assert abs(wrong[0] - f1) > 0.01 * f1 or abs(wrong[1] - f2) > 0.01 * f2
    with pytest.raises(EstimationError, match="no positive focal"):
        focals_from_homography(_K(1000, c2) @ np.linalg.inv(_K(1000, c1)), c1, c2)  # no rotation at all


def test_pair_fit_recovers_both_focals_and_the_angles(rng):
    x1, x2, _ = _pair(rng, 1100.0, 3300.0, 2.0, 1.0, tilt1_deg=-5.0, n=400, noise=0.2)
    fit = fit_zoom_rotations([(0, 1, x1, x2)], 2, [[639.5, 479.5]] * 2, tilt1=np.radians(-5.0))
    im0, im1 = fit.images
    # tolerance: 4 standard errors (about 1 % of f at this noise and a 2.2 degree turn)
    assert abs(im0.focal_px - 1100.0) < 4 * im0.focal_se and abs(im1.focal_px - 3300.0) < 4 * im1.focal_se
    assert abs(np.degrees(im1.pan) - 2.0) < 4 * np.degrees(im1.pan_se)
    assert abs(np.degrees(im1.tilt) - 1.0) < 4 * np.degrees(im1.tilt_se)
    d = fit.as_dict()
    assert d["images"][1]["focal_px"] == im1.focal_px and d["images"][0]["focal_px_se"] > 0
    assert d["zoom_changed"] and d["pure_rotation"]


def test_standard_errors_match_monte_carlo():
    rng = np.random.default_rng(7)
    est, se = [], []
    for _ in range(60):
        x1, x2, _ = _pair(rng, 1100.0, 2200.0, 4.0, 2.0, n=150, noise=0.5)
        fit = fit_zoom_rotations([(0, 1, x1, x2)], 2, [[639.5, 479.5]] * 2)
        est.append([fit.images[0].focal_px, fit.images[1].focal_px, fit.images[1].pan])
        se.append([fit.images[0].focal_se, fit.images[1].focal_se, fit.images[1].pan_se])
    ratio = np.std(est, axis=0) / np.mean(se, axis=0)
    # 60 trials: the sample std is within about +-25 % of sigma (3 sigma of its own sampling error ~ 9 %)
    assert np.all((ratio > 0.75) & (ratio < 1.33)), ratio


def test_sweep_with_distortion_head_errors_and_a_model_at_known_zooms(rng):
    m = default_model((1280, 720), (900.0, 2700.0), k1_range=(-0.12, -0.02))
    s = make_sweep(rng, model=m, n_points=300, noise_px=0.2, commanded=[[-300, 500, 0.2], [100, 200, 0.6]],
                   head=HeadErrors(0.0, 0.0))
    p = s.pairs[0]
    k0, k1 = s.intrinsics
    # known zoom readings: the model's intrinsics (distortion included) give both focal lengths; only angles fit
    fit = estimate_zoom_rotation(pts1=p.pts1, pts2=p.pts2, image_size=(1280, 720), model=m, zooms=[0.2, 0.6],
                                 zoom_changed=False, tilt1=np.radians(s.tilt_deg[0]))
    assert not fit.as_dict()["focal_estimated"]
    assert fit.pan_deg == pytest.approx(p.pan_deg, abs=5e-3) and fit.tilt_deg == pytest.approx(p.tilt_deg, abs=5e-3)
    # estimated focal lengths with the model's distortion and principal points
    fit = estimate_zoom_rotation(pts1=p.pts1, pts2=p.pts2, image_size=(1280, 720), model=m, zooms=[0.2, 0.6],
                                 tilt1=np.radians(s.tilt_deg[0]))
    for im, k in zip(fit.images, (k0, k1), strict=True):
        assert abs(im.focal_px - k.fx) < 4 * im.focal_se
    # ignoring the distortion (k1 = -0.1 at the wide end) is visibly worse
    bad = estimate_zoom_rotation(pts1=p.pts1, pts2=p.pts2, image_size=(1280, 720), tilt1=np.radians(s.tilt_deg[0]))
    assert bad.rms_px > 1.5 * fit.rms_px


def test_three_images_jointly(rng):
    m = default_model((1280, 720), (900.0, 2700.0))
    s = make_sweep(rng, model=m, n_points=300, noise_px=0.2, commanded=[[-300, 500, 0.0], [-50, 300, 0.3],
                                                                        [200, 600, 0.6]])
    pairs = [(p.first, p.second, p.pts1, p.pts2) for p in s.pairs]
    centers = [[k.ox, k.oy] for k in s.intrinsics]
    fit = fit_zoom_rotations(pairs, 3, centers, tilt1=np.radians(s.tilt_deg[0]))
    for im, k in zip(fit.images, s.intrinsics, strict=True):
        assert abs(im.focal_px - k.fx) < 4 * im.focal_se
    assert np.degrees(fit.images[2].pan) == pytest.approx(s.pan_deg[2] - s.pan_deg[0], abs=0.02)


def test_refusals(rng):
    x1, x2, _ = _pair(rng, 1000.0, 1500.0, 0.003, 0.0, n=200, noise=0.3)
    with pytest.raises((DegenerateDataError, EstimationError), match="not determined|too small"):
        fit_zoom_rotations([(0, 1, x1, x2)], 2, [[639.5, 479.5]] * 2)
    # a camera that turned, zoomed and moved 0.3 m in front of a scene at 2 and 6 m: no rotation explains it
    x1 = rng.uniform([0, 0], [W, H_], (400, 2))
    depth = rng.choice([2.0, 6.0], len(x1))  # interleaved depth layers over the whole image
    X = (np.column_stack([x1, np.ones(len(x1))]) @ np.linalg.inv(_K(1000.0, (639.5, 479.5))).T) * depth[:, None]
    R = relative_rotation(0, 0, np.radians(3), 0)
    x2h = (X @ R.T + [-0.3, 0, 0]) @ _K(1500.0, (639.5, 479.5)).T
    x2 = x2h[:, :2] / x2h[:, 2:]
    with pytest.raises(EstimationError, match="camera moved|homography|inlier"):
        fit_zoom_rotations([(0, 1, x1, x2)], 2, [[639.5, 479.5]] * 2)
    with pytest.raises(InputError, match="principal points"):
        fit_zoom_rotations([(0, 1, x1, x2)], 2, [[639.5, 479.5]])
    with pytest.raises(InputError, match="one zoom reading per image"):
        estimate_zoom_rotation(pts1=x1, pts2=x2, image_size=(W, H_), model=default_model(), zooms=[0.5])


def test_zoom_hint(rng):
    import re

    x1, x2, _ = _pair(rng, 1100.0, 1650.0, 3.0, 1.0, n=300, noise=0.3)
    hint = zoom_hint(x1, x2, (W, H_))
    f1, f2 = (float(v) for v in re.search(r"fits \((\d+) and (\d+) px", hint).groups())
    assert abs(f1 / 1100.0 - 1) < 0.01 and abs(f2 / 1650.0 - 1) < 0.01 and "--zoom-changed" in hint
    x1, x2, _ = _pair(rng, 1100.0, 1100.0, 3.0, 1.0, n=300, noise=0.3)
    assert zoom_hint(x1, x2, (W, H_)) is None  # one focal length: no zoom to blame


def test_one_sided_noise_and_the_focal_ratio_standard_errors_match_monte_carlo():
    """Lucas-Kanade matches: image 1's corners exact, the error in image 2 only (``noise=[(0, 1)]``); the fit is
    then one-sided and its standard errors (focal lengths, their ratio, pan) match the scatter."""
    rng = np.random.default_rng(8)
    est, se = [], []
    for _ in range(60):
        x1, x2, _ = _pair(rng, 1100.0, 1650.0, 4.0, 2.0, n=150, noise=0.0)
        x2 = x2 + rng.normal(0, 0.05, x2.shape)
        fit = fit_zoom_rotations([(0, 1, x1, x2)], 2, [[639.5, 479.5]] * 2, noise=[(0.0, 1.0)])
        a, b = fit.images
        est.append([a.focal_px, b.focal_px, b.focal_ratio, b.pan])
        se.append([a.focal_se, b.focal_se, b.focal_ratio_se, b.pan_se])
    ratio = np.std(est, axis=0) / np.mean(se, axis=0)
    # 60 trials: the sample std is within about +-25 % of sigma (3 sigma of its own sampling error ~ 9 %)
    assert np.all((ratio > 0.75) & (ratio < 1.33)), ratio
    assert abs(np.mean(est, axis=0)[2] - 1.5) < 3 * np.mean(se, axis=0)[2] / np.sqrt(60)
    # the ratio is far firmer than either focal length (the scale they share is what the data pin least)
    assert np.mean(se, axis=0)[2] < 0.2 * np.mean(se, axis=0)[1] / 1650.0
    with pytest.raises(InputError, match="variance shares"):
        fit_zoom_rotations([(0, 1, x1, x2)], 2, [[639.5, 479.5]] * 2, noise=[(0.0, 0.0)])


def test_a_narrow_field_of_view_warns_with_the_ratio(rng):
    from ptzcal.errors import PtzcalWarning

    x1, x2, _ = _pair(rng, 9000.0, 13500.0, 1.5, 0.6, n=300, noise=0.05)
    with pytest.warns(PtzcalWarning, match=r"only determined to .* %.*f2/f1 = 1\.(5|49)"):
        fit = fit_zoom_rotations([(0, 1, x1, x2)], 2, [[639.5, 479.5]] * 2)
    assert fit.as_dict()["images"][1]["focal_ratio"] == pytest.approx(1.5, abs=4 * fit.images[1].focal_ratio_se)


@pytest.mark.filterwarnings("ignore::ptzcal.errors.PtzcalWarning")
def test_the_noise_covariance_is_the_cramer_rao_bound_of_the_correspondences():
    """``fit.noise_covariance`` is sigma^2 (J^T J)^-1 with sigma from the residuals: for Gaussian noise of known sigma
    on one side it equals the bound computed with the true sigma, the scatter of the estimates reaches it, and the
    reported covariance (with the systematic floor and the cluster-robust raise) is never below it."""
    rng = np.random.default_rng(21)
    sigma = 0.05
    est, bound, reported = [], [], []
    for _ in range(40):
        x1, x2, H = _pair(rng, 9000.0, 13500.0, 1.5, 0.6, n=400, noise=0.0)
        x2 = x2 + rng.normal(0, sigma, x2.shape)
        fit = fit_zoom_rotations([(0, 1, x1, x2)], 2, [[639.5, 479.5]] * 2, noise=[(0.0, 1.0)], systematic_px=0.002)
        k = fit.noise_covariance.shape[0] - 2
        # the bound with the true sigma: the one-sided Jacobian at the truth, by central differences
        true_x = np.concatenate([[np.radians(1.5), np.radians(0.6)], [9000.0, 13500.0]])

        def model(x, pts=x1):
            R = relative_rotation(0, 0, x[0], x[1])
            return transfer(_K(x[3], (639.5, 479.5)) @ R @ np.linalg.inv(_K(x[2], (639.5, 479.5))), pts).ravel()

        steps = np.array([1e-7, 1e-7, 1e-2, 1e-2])
        J = np.column_stack([(model(true_x + s * e) - model(true_x - s * e)) / (2 * s)
                             for s, e in zip(steps, np.eye(4), strict=True)])
        crlb = sigma ** 2 * np.linalg.inv(J.T @ J)
        est.append(fit.images[0].focal_px)
        bound.append([np.sqrt(fit.noise_covariance[k, k]), np.sqrt(crlb[2, 2])])
        reported.append(fit.images[0].focal_se)
    bound = np.array(bound)
    # sigma from 400 residuals: within a few % of the true one (and the Jacobians at the estimate and the truth agree)
    assert np.allclose(bound[:, 0], bound[:, 1], rtol=0.1)
    # 40 trials: the sample std is within about +-11 % of its value (3 sigma ~ 34 %)
    assert 0.7 < np.std(est, ddof=1) / np.mean(bound[:, 1]) < 1.35
    assert np.all(np.array(reported) >= bound[:, 0] * (1 - 1e-9))
