"""geometry.zoom_ratio: the rotation and the zoom ratio of a pair whose reference intrinsics are known, against
synthetic truth (exact, Monte Carlo of the standard errors, a wrong reference focal length, undetermined cases)."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.errors import EstimationError, InputError
from ptzcal.geometry.camera import Intrinsics
from ptzcal.geometry.homography import rotation_homography, transfer
from ptzcal.geometry.rotation_fit import prepare_pairs, rotation_from_params
from ptzcal.geometry.zoom_ratio import MAX_RATIO_SE, fit_zoom_ratio

CAM = Intrinsics.from_focal(700.0, 640, 480)


def _pair(rng, ratio, pan_deg, tilt_deg, tilt1_deg=-20.0, n=400, noise_px=0.0, lo=(0, 0), hi=(640, 480), cam=CAM):
    """Matches of a camera turning by (pan, tilt) from tilt1 while its focal length changes by ``ratio``."""
    R12 = rotation_from_params(np.radians([pan_deg, tilt_deg]), "pan-tilt", np.radians(tilt1_deg))
    K2 = cam.replace(fx=cam.fx * ratio, fy=cam.fy * ratio).K
    x1 = rng.uniform(lo, hi, (n, 2))
    x2 = transfer(rotation_homography(cam.K, R12, K2), x1)
    return x1 + rng.normal(0, noise_px, x1.shape), x2 + rng.normal(0, noise_px, x2.shape)


def _fit(x1, x2, cam=CAM, tilt1_deg=-20.0, **kw):
    return fit_zoom_ratio(prepare_pairs([(0, 1, x1, x2)], cam)[0], cam, tilt1=np.radians(tilt1_deg), **kw)


@pytest.mark.parametrize("ratio, pan_deg, tilt_deg", [(1.0, 0.0, 0.0), (1.02, 0.3, -0.1), (0.97, -1.5, 0.8),
                                                      (1.03, 0.002, 0.001)])
def test_exact_matches_give_the_truth(ratio, pan_deg, tilt_deg):
    x1, x2 = _pair(np.random.default_rng(1), ratio, pan_deg, tilt_deg)
    fit = _fit(x1, x2, systematic_px=0.0)
    assert fit.ratio == pytest.approx(ratio, abs=1e-9)
    assert fit.pan_deg == pytest.approx(pan_deg, abs=1e-7) and fit.tilt_deg == pytest.approx(tilt_deg, abs=1e-7)
    assert fit.determined and fit.coverage["cells_fraction"] == 1.0


def test_standard_errors_match_the_monte_carlo_scatter():
    """0.3 px noise, 300 matches, 60 trials: the scatter of ratio and angles within 0.7..1.4 of the mean SE, and
    the truth within 3 SE in at least 57 of 60 trials; tiny drifts (0.05 deg): the ratio owes nothing to the angle."""
    rng = np.random.default_rng(7)
    est, se = [], []
    for _ in range(60):
        x1, x2 = _pair(rng, 1.015, 0.05, -0.03, n=300, noise_px=0.3)
        fit = _fit(x1, x2, systematic_px=0.0)
        est.append([fit.ratio, fit.pan_deg, fit.tilt_deg])
        se.append([fit.ratio_se, np.degrees(fit.pan_se), np.degrees(fit.tilt_se)])
    est, se = np.array(est), np.array(se)
    err = est - [1.015, 0.05, -0.03]
    ratio = err.std(axis=0) / se.mean(axis=0)
    assert np.all((ratio > 0.7) & (ratio < 1.4)), ratio
    assert np.all(np.sum(np.abs(err) <= 3 * se, axis=0) >= 57)
    assert np.abs(err[:, 0]).max() < min(5e-4, 5 * se[:, 0].mean())  # 300 matches at 0.3 px: SE about 7e-5


def test_the_ratio_does_not_need_the_exact_focal_length():
    """A reference focal length 10 % wrong: the ratio (the magnification about the principal point) comes out the
    same to 1e-4 at a 0.5 degree drift (3e-5 measured); the angles scale with the focal length roughly, as in any
    fixed-focal fit."""
    x1, x2 = _pair(np.random.default_rng(3), 1.02, 0.5, 0.2)
    wrong = CAM.replace(fx=770.0, fy=770.0)
    fit = _fit(x1, x2, cam=wrong, systematic_px=0.0)
    assert fit.ratio == pytest.approx(1.02, abs=1e-4)
    assert 0.44 < fit.pan_deg < 0.47  # the angles do need it: about 0.5 deg x 700 / 770


def test_matches_bunched_near_one_point_leave_the_ratio_undetermined():
    """Matches within 8 px of one point, 0.3 px noise: the magnification is hidden in the noise; the fit says so
    (``determined`` False, a standard error beyond MAX_RATIO_SE) rather than giving a number."""
    x1, x2 = _pair(np.random.default_rng(5), 1.0, 0.2, 0.1, n=200, noise_px=0.3, lo=(312, 232), hi=(328, 248))
    fit = _fit(x1, x2)
    assert fit.ratio_se > MAX_RATIO_SE and not fit.determined


def test_a_moving_camera_is_refused():
    """Matches of one homography that no rotation and zoom explain (stretched 3 % across, not down: a camera
    that moved in front of a plane) raise EstimationError naming what was left."""
    rng = np.random.default_rng(2)
    x1, x2 = _pair(rng, 1.0, 1.0, 0.0, n=300)
    x2[:, 0] = 319.5 + 1.03 * (x2[:, 0] - 319.5)
    with pytest.raises(EstimationError, match="rotation-and-zoom model leaves"):
        _fit(x1, x2)


def test_bad_arguments():
    x1, x2 = _pair(np.random.default_rng(0), 1.0, 0.1, 0.0)
    pair = prepare_pairs([(0, 1, x1, x2)], CAM)[0]
    with pytest.raises(InputError, match="MatchedPair"):
        fit_zoom_ratio((x1, x2), CAM)
    with pytest.raises(InputError, match="Intrinsics"):
        fit_zoom_ratio(pair, CAM.K)
    with pytest.raises(InputError, match="motion"):
        fit_zoom_ratio(pair, CAM, motion="zoom")
