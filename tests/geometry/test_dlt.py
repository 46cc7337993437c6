"""ptzcal.geometry.dlt: pinv / normalized DLT, refinement, standard errors, RANSAC, degeneracies."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptzcal.errors import DegenerateDataError, EstimationError, InputError, PtzcalWarning
from ptzcal.geometry import dlt
from ptzcal.synth.rig import make_rig
from tests.strategies import intrinsics, rotations


def same_up_to_scale(P, Q) -> float:
    """Max abs difference of P and Q after scaling both to unit Frobenius norm with the same sign."""
    P = P / np.linalg.norm(P)
    Q = Q / np.linalg.norm(Q)
    return float(min(np.abs(P - Q).max(), np.abs(P + Q).max()))



@pytest.mark.parametrize("seed", range(12))
def test_round_trip_noise_free(seed):
    rig = make_rig(seed, n_points=30, noise_px=0.0, aspect=1 + 0.02 * (seed % 3), focal_px=600 + 150 * seed)
    for method in ("dlt", "pinv"):
        P = dlt.estimate(rig.world, rig.image, method=method, refine=False).camera_matrix
        assert same_up_to_scale(P, rig.P) < 1e-9
    est = dlt.estimate(rig.world, rig.image)
    np.testing.assert_allclose(est.camera_matrix, rig.P, rtol=0, atol=1e-7 * np.abs(rig.P).max())
    np.testing.assert_allclose(est.intrinsics.as_dict()["fx"], rig.K[0, 0], rtol=1e-9)
    np.testing.assert_allclose([est.intrinsics.fy, est.intrinsics.ox, est.intrinsics.oy],
                               [rig.K[1, 1], rig.K[0, 2], rig.K[1, 2]], rtol=1e-9)
    np.testing.assert_allclose(est.rotation, rig.R, atol=1e-10)
    np.testing.assert_allclose(est.translation, rig.T, atol=1e-10)
    assert est.rms_px < 1e-6


def test_camera_matrix_scale_and_sign():
    rig = make_rig(5, n_points=40, noise_px=0.3)
    for refine in (False, True):
        P = dlt.estimate(rig.world, rig.image, refine=refine).camera_matrix
        assert np.linalg.norm(P[2, :3]) == pytest.approx(1.0, abs=1e-12)
        assert (dlt.homogeneous(rig.world) @ P[2] > 0).all()  # positive depths
    # the scale rule does not depend on the sign or scale of the input matrix
    np.testing.assert_allclose(dlt.normalize_camera_matrix(-7.5 * rig.P, rig.world), rig.P, atol=1e-12)


@pytest.mark.parametrize("n", [6, 50, 2000])
def test_normal_matrix_equals_svd_of_A(rng, n):
    rig = make_rig(int(rng.integers(1000)), n_points=n, noise_px=1.0, image_size=(4000, 3000), focal_px=1500)
    P_fast = dlt.dlt_normalized(rig.world, rig.image)
    P_svd = dlt.dlt_svd(rig.world, rig.image)
    assert same_up_to_scale(P_fast, P_svd) < 1e-9
    rms_fast = np.sqrt(np.mean(dlt.reprojection_errors(P_fast, rig.world, rig.image) ** 2))
    rms_svd = np.sqrt(np.mean(dlt.reprojection_errors(P_svd, rig.world, rig.image) ** 2))
    assert rms_fast == pytest.approx(rms_svd, rel=1e-9)


def test_reprojection_errors_vectorized_and_known():
    P = np.hstack([np.eye(3), [[0], [0], [2]]])  # K = I, T = (0, 0, 2)
    world = np.array([[0.0, 0, 0], [2, 0, 0], [0, 0, -2]])
    image = np.array([[0.0, 0], [0, 0], [0, 0]])
    err = dlt.reprojection_errors(P, world, image)
    assert err[0] == 0 and err[1] == pytest.approx(1.0) and np.isinf(err[2])  # on the principal plane: inf


def test_analytic_jacobian_matches_finite_differences(rng):
    rig = make_rig(3, n_points=20, noise_px=0.5, skew=3.0)
    m = dlt._Model(rig.world, rig.image, rig.R, free_skew=True)
    p = m.pack(rig.K, np.array([0.05, -0.1, 0.2]), rig.T)
    J = m.jacobian(p)
    Jn = np.empty_like(J)
    for i in range(p.size):  # a loop over the 11 parameters, not over points
        h = 1e-6 * max(1.0, abs(p[i]))
        d = np.zeros_like(p)
        d[i] = h
        Jn[:, i] = (m.residuals(p + d) - m.residuals(p - d)) / (2 * h)
    np.testing.assert_allclose(J, Jn, atol=1e-5 * np.abs(J).max())


def test_refined_intrinsics_within_standard_errors():
    """z-scores of fx, fy, ox, oy over 40 seeded noisy rigs: |z| < 4 each, and their spread near 1."""
    z = []
    for seed in range(40):
        rig = make_rig(seed, n_points=60, noise_px=0.5)
        est = dlt.estimate(rig.world, rig.image)
        se = est.standard_errors
        i = est.intrinsics
        z.append([(i.fx - rig.K[0, 0]) / se["fx"], (i.fy - rig.K[1, 1]) / se["fy"],
                  (i.ox - rig.K[0, 2]) / se["ox"], (i.oy - rig.K[1, 2]) / se["oy"]])
        assert est.refined and est.rms_px < 1.0
    z = np.array(z)
    assert np.abs(z).max() < 4.0  # P(|z| > 4) ~ 6e-5 per value, ~1% over these 160
    # 160 values: the spread of honest z-scores is 1 +- 0.056; 0.8..1.2 allows 3.5 sigma
    assert 0.8 < z.std() < 1.2  # standard errors neither too small nor too large
    assert est.covariance.shape == (10, 10) and len(est.covariance_names) == 10


def test_free_skew_recovers_skew():
    rig = make_rig(11, n_points=150, noise_px=0.2, skew=8.0)
    est = dlt.estimate(rig.world, rig.image, free_skew=True)
    assert est.intrinsics.skew == pytest.approx(8.0, abs=4 * est.standard_errors["skew"])
    assert est.standard_errors["skew"] < 2.0
    fixed = dlt.estimate(rig.world, rig.image)
    assert fixed.intrinsics.skew == 0.0 and "skew" not in fixed.standard_errors
    assert est.rms_px < fixed.rms_px


def test_mirrored_image_axes():
    """v pointing up (left-handed image axes): the refined camera has fy < 0 and a proper R."""
    rig = make_rig(2, n_points=60, noise_px=0.3)
    h = rig.image_size[1]
    flipped = np.column_stack([rig.image[:, 0], (h - 1) - rig.image[:, 1]])
    est = dlt.estimate(rig.world, flipped)
    assert est.intrinsics.fy < 0 and est.intrinsics.fx > 0
    assert np.linalg.det(est.rotation) == pytest.approx(1.0)
    assert abs(abs(est.intrinsics.fy) - rig.K[1, 1]) < 5 * est.standard_errors["fy"]
    assert est.rms_px < 0.6


def test_pinv_warns_and_fails_when_a34_is_zero():
    rig = make_rig(3, n_points=60, noise_px=0.5, a34_zero=True)
    assert abs(rig.P[2, 3]) < 1e-12
    with pytest.warns(PtzcalWarning, match="principal plane"):
        bad = dlt.estimate(rig.world, rig.image, method="pinv", refine=False)
    assert bad.rms_px > 5.0 and bad.warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error", PtzcalWarning)  # the default method must not warn
        good = dlt.estimate(rig.world, rig.image)
    assert good.rms_px < 0.8
    assert abs(good.intrinsics.fx - rig.K[0, 0]) < 4 * good.standard_errors["fx"]


def test_pinv_is_fine_and_silent_away_from_a34_zero():
    rig = make_rig(4, n_points=60, noise_px=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error", PtzcalWarning)
        est = dlt.estimate(rig.world, rig.image, method="pinv", refine=False)
    assert est.rms_px < 0.8 and not est.warnings and est.method == "pinv"


def test_ransac_finds_the_outliers():
    rig = make_rig(8, n_points=120, noise_px=0.5, outlier_fraction=0.3)
    est = dlt.estimate(rig.world, rig.image, ransac_px=3.0, rng=1)
    assert np.array_equal(est.inliers, ~rig.outliers)
    assert est.rms_px < 0.8
    assert abs(est.intrinsics.fx - rig.K[0, 0]) < 4 * est.standard_errors["fx"]
    np.testing.assert_array_equal(est.as_dict()["inlier_indices"], np.flatnonzero(~rig.outliers))
    # without RANSAC the outliers ruin the fit
    assert dlt.estimate(rig.world, rig.image, refine=False).rms_px > 20


def test_ransac_refuses_nonsense():
    rng = np.random.default_rng(0)
    world = rng.random((40, 3))
    image = rng.random((40, 2)) * 1000
    with pytest.raises(EstimationError, match="RANSAC"):
        dlt.estimate(world, image, ransac_px=0.01, rng=0)
    with pytest.raises(InputError, match="positive"):
        dlt.estimate(world, image, ransac_px=-1)


def test_too_few_points_message():
    with pytest.raises(InputError) as e:
        dlt.estimate(np.zeros((5, 3)), np.zeros((5, 2)))
    assert str(e.value) == "image points must have shape (N, 2) with N >= 6, got (5, 2)"


@pytest.mark.parametrize("make, exc, match", [
    (lambda w, i: (w[:-1], i), InputError, "same count"),
    (lambda w, i: (w, i[:, :1]), InputError, r"shape \(N, 2\)"),
    (lambda w, i: (np.vstack([w[:-1], [[np.nan, 0, 0]]]), i), InputError, "non-finite"),
    (lambda w, i: (w, np.vstack([i[:-1], [[np.inf, 0]]])), InputError, "non-finite"),
    (lambda w, i: (np.vstack([w[:-1], w[:1]]), i), DegenerateDataError, "duplicates row 0"),
    (lambda w, i: (np.column_stack([w[:, :2], np.zeros(len(w))]), i), DegenerateDataError, "coplanar"),
    (lambda w, i: (np.outer(np.arange(len(w)), [1.0, 2.0, 3.0]), i), DegenerateDataError, "collinear"),
    (lambda w, i: (w, np.tile([[300.0, 200.0]], (len(w), 1))), DegenerateDataError, "rank deficient"),
])
def test_bad_input(make, exc, match):
    rig = make_rig(0, n_points=20, noise_px=0.5)
    world, image = make(rig.world, rig.image)
    with pytest.raises(exc, match=match):
        dlt.estimate(world, image)
    with pytest.raises(exc, match=match):
        dlt.dlt_normalized(world, image)


def test_limit_checks_name_the_row_and_the_spread():
    """The bounds and spreads of check_correspondences, from column extremes, on both signs."""
    rig = make_rig(0, n_points=20, noise_px=0.5)
    image = rig.image.copy()
    image[7, 1] = -2e9
    with pytest.raises(InputError, match=r"image point at row 7 is \(.*, -2e\+09\): pixel coordinates must be within"):
        dlt.estimate(rig.world, image)
    world = rig.world * 1e98 + 0.99e100
    world[4, 2] = 1.01e100
    with pytest.raises(InputError, match=r"world point at row 4 is .*: give world points in a unit"):
        dlt.estimate(world, rig.image)
    world = rig.world.copy()
    world[5] = [-1e101, 0.0, 0.0]  # below the others
    span = float(np.abs(world - world.mean(axis=0)).max())
    with pytest.raises(InputError, match=f"world points span {span:.3g} units".replace("+", r"\+")):
        dlt.estimate(world, rig.image)
    tight = np.tile([[300.0, 200.0]], (20, 1))
    tight[3, 1] -= 4e-10  # below the others: the spread is the centroid minus the minimum
    spread = float(np.abs(tight - tight.mean(axis=0)).max())
    with pytest.raises(DegenerateDataError, match=f"all image points lie within {spread:.3g} px of their centroid"):
        dlt.estimate(rig.world, tight)


def test_bad_method():
    rig = make_rig(0, n_points=20)
    with pytest.raises(InputError, match="method must be one of"):
        dlt.estimate(rig.world, rig.image, method="svd")
    for bad in (0, -3, 2.5, True):  # scipy's own ValueError must not leak
        with pytest.raises(InputError, match="max_iterations must be a positive integer"):
            dlt.estimate(rig.world, rig.image, max_iterations=bad)


def test_zhang_planar_data_refused_as_coplanar(shared_data):
    model = np.loadtxt(shared_data("zhang", "Model.txt")).reshape(-1, 2)  # 4 corners (x y) per row
    image = np.loadtxt(shared_data("zhang", "data1.txt")).reshape(-1, 2)
    assert model.shape == image.shape == (256, 2)
    world = np.column_stack([model, np.zeros(len(model))])
    with pytest.raises(DegenerateDataError, match="coplanar"):
        dlt.estimate(world, image)


def merton_view(shared_data, view: int):
    """World points, their pixels in ``view`` (1..3) and the authors' P (corner rows are 0-based)."""
    root = shared_data("merton1")
    X = np.loadtxt(root / "3D" / "p3d")
    rows = [line.split() for line in (root / "2D" / "nview-corners").read_text().splitlines() if line.strip()]
    idx = np.array([[-1 if c == "*" else int(c) for c in r] for r in rows])[:, view - 1]
    corners = np.loadtxt(root / "2D" / f"{view:03d}.corners")
    P = np.loadtxt(root / "2D" / f"{view:03d}.P")
    seen = idx >= 0
    return X[seen], corners[idx[seen]], P


@pytest.mark.parametrize("view, n, authors_rms, fx, fy, ox, oy", [
    (1, 575, 0.185, 1116.0, 1101.8, 435.7, 351.6),
    (2, 626, 0.160, 1132.5, 1111.7, 448.7, 359.7),
    (3, 474, 0.154, 1094.5, 1093.1, 432.1, 364.4),
])
def test_merton_college_reaches_authors_rms(shared_data, view, n, authors_rms, fx, fy, ox, oy):
    """Tolerances: the unrefined DLT within 0.5% of the authors' RMS, the refined (ML) estimate at or
    below it (+0.1%); free-skew intrinsics within 0.2 px of the decomposed authors' P (data/README.md)."""
    world, image, P_authors = merton_view(shared_data, view)
    assert len(world) == n
    rms_authors = np.sqrt(np.mean(dlt.reprojection_errors(P_authors, world, image) ** 2))
    assert rms_authors == pytest.approx(authors_rms, abs=5e-4)
    lin = dlt.estimate(world, image, refine=False)
    assert lin.rms_px <= rms_authors * 1.005
    ref = dlt.estimate(world, image)
    assert ref.rms_px <= rms_authors * 1.001
    skew = dlt.estimate(world, image, free_skew=True)
    assert skew.rms_px <= rms_authors * 1.001
    i = skew.intrinsics
    np.testing.assert_allclose([i.fx, i.fy, i.ox, i.oy], [fx, fy, ox, oy], atol=0.2)
    assert same_up_to_scale(skew.camera_matrix, P_authors) < 1e-3


@settings(deadline=None)
@given(cam=intrinsics(skew=True), R=rotations(), seed=st.integers(0, 2 ** 31))
def test_round_trip_arbitrary_cameras(cam, R, seed):
    """Any camera (skewed, any orientation): points spread in a frustum in front of it, no noise.
    The DLT recovers P up to scale to 1e-7, the free-skew refinement K, R, T to 1e-6 relative."""
    rng = np.random.default_rng(seed)
    w, h = cam.image_size
    pix = rng.random((40, 2)) * [w - 1, h - 1]
    depth = rng.uniform(2.0, 10.0, 40)
    rays = np.column_stack([pix, np.ones(40)]) @ np.linalg.inv(cam.K).T
    C = rng.normal(0.0, 5.0, 3)
    world = (rays * depth[:, None]) @ R + C  # X = R^T (d K^-1 x) + C
    T = -R @ C
    P_true = cam.K @ np.hstack([R, T[:, None]])
    est = dlt.estimate(world, pix, free_skew=True)
    assert same_up_to_scale(dlt.dlt_normalized(world, pix), P_true) < 1e-7
    K = est.intrinsics.K
    np.testing.assert_allclose(K, cam.K, rtol=1e-6, atol=1e-6 * cam.fx)
    np.testing.assert_allclose(est.rotation, R, atol=1e-6)
    np.testing.assert_allclose(est.translation, T, atol=1e-6 * max(1.0, np.abs(T).max()))
    assert est.rms_px < 1e-5


def test_krt_split_with_and_without_points():
    """The refinement start: K, R, T from P; without points P's sign is taken as given (depth > 0)."""
    rig = make_rig(6, n_points=30, noise_px=0.0)
    for points in (None, rig.world, rig.world.mean(axis=0)):
        K, R, T = dlt.krt_from_camera_matrix(rig.P, points)
        np.testing.assert_allclose(K, rig.K, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(R, rig.R, atol=1e-9)
        np.testing.assert_allclose(T, rig.T, atol=1e-9)
    # a34 = 0 (the world origin on the principal plane) does not confuse the sign
    rig0 = make_rig(6, n_points=30, noise_px=0.0, a34_zero=True)
    K, R, T = dlt.krt_from_camera_matrix(rig0.P)
    np.testing.assert_allclose(R, rig0.R, atol=1e-9)


# ---- is zero skew right? (issue 11 item 3) and which point is off (issue 11)


def _quiet_estimate(world, image, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PtzcalWarning)
        return dlt.estimate(world, image, **kw)


def test_zero_skew_on_a_skewed_camera_warns_naming_free_skew():
    """A 20-point rig whose camera has 7.7 px of skew, like the course data set of issue 11 (DLT RMS 0.868 px,
    zero-skew refinement 0.974 px): the F test rejects zero skew and the warning names --free-skew."""
    rig = make_rig(21, n_points=20, noise_px=0.75, skew=7.7)
    assert _quiet_estimate(rig.world, rig.image, refine=False).rms_px == pytest.approx(0.868, abs=0.01)
    with pytest.warns(PtzcalWarning, match=r"zero skew does not fit.*free_skew=True.*--free-skew"):
        est = dlt.estimate(rig.world, rig.image)
    assert est.rms_px == pytest.approx(0.974, abs=0.01)
    t = est.zero_skew_test
    assert not t["fits"] and t["p_value"] < 0.05 and t["rms_free_skew_px"] < 0.87
    assert any("--free-skew" in w for w in est.as_dict()["warnings"])
    assert est.as_dict()["zero_skew_test"]["fits"] is False
    # the free-skew fit it recommends: no test, no warning, the skew within 3 standard errors of the truth
    with warnings.catch_warnings():
        warnings.simplefilter("error", PtzcalWarning)
        free = dlt.estimate(rig.world, rig.image, free_skew=True)
    assert free.zero_skew_test is None and "zero_skew_test" not in free.as_dict()
    assert abs(free.intrinsics.skew - 7.7) < 3 * free.standard_errors["skew"]


def test_zero_skew_test_false_alarm_rate_is_near_its_level():
    """On zero-skew cameras the p-values are about uniform: the warning rate at level 0.05 over 100 seeded
    20-point rigs is near 5% (measured over 400 rigs each: 4.75% at 20 points, 4.0% at 60, 5.25% at 300)."""
    p = np.array([_quiet_estimate(*(lambda r: (r.world, r.image))(make_rig(s, n_points=20, noise_px=0.5)))
                  .zero_skew_test["p_value"] for s in range(100)])
    assert 0.01 <= np.mean(p < 0.05) <= 0.12
    assert 0.4 < p.mean() < 0.6 and 0.15 < np.mean(p < 0.25) < 0.35


def test_zero_skew_test_on_exact_data():
    rig = make_rig(3, n_points=30, noise_px=0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", PtzcalWarning)  # rounding is not evidence against zero skew
        assert dlt.estimate(rig.world, rig.image).zero_skew_test["fits"]
    rig = make_rig(3, n_points=30, noise_px=0.0, skew=2.0)
    assert not _quiet_estimate(rig.world, rig.image).zero_skew_test["fits"]


def test_zero_skew_test_level_is_checked():
    rig = make_rig(3, n_points=30, noise_px=0.5)
    with pytest.raises(InputError, match="skew_test_level"):
        dlt.estimate(rig.world, rig.image, skew_test_level=1.5)
    assert _quiet_estimate(rig.world, rig.image, skew_test_level=1e-9).zero_skew_test["level"] == 1e-9


def test_a_mis_clicked_point_is_named():
    rig = make_rig(4, n_points=20, noise_px=0.5)
    image = rig.image.copy()
    image[7, 0] += 8.0  # one point clicked 8 px to the right
    with pytest.warns(PtzcalWarning, match=r"point 7 \(0-based row\) is .* px off.*--ransac"):
        est = dlt.estimate(rig.world, image)
    worst = est.as_dict()["worst_points"]
    assert worst[0]["index"] == 7 and len(worst) == dlt.WORST_POINTS
    assert [w["residual_px"] for w in worst] == sorted((w["residual_px"] for w in worst), reverse=True)
    assert worst[0]["residual_px"] == pytest.approx(est.residuals_px[7])


def test_stand_out_false_alarm_rate_is_low():
    """No mis-click: the warning (Bonferroni level 0.1%) fires on at most a few of 100 seeded rigs (measured
    over 300: 0.7% at 12 points, none at 20 and 60)."""
    rate = np.mean([any("mis-clicked" in w for w in _quiet_estimate(r.world, r.image).warnings)
                    for r in (make_rig(s, n_points=20, noise_px=0.5) for s in range(100))])
    assert rate <= 0.02


def test_worst_points_with_ransac_are_inliers_only():
    rig = make_rig(5, n_points=60, noise_px=0.3, outlier_fraction=0.1)
    est = _quiet_estimate(rig.world, rig.image, ransac_px=3.0, rng=1)
    worst = est.as_dict()["worst_points"]
    assert all(est.inliers[w["index"]] for w in worst)
    assert est.as_dict(residuals=True)["residuals_px"].shape == (60,)
    assert "residuals_px" not in est.as_dict()
