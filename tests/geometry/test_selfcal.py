"""ptzcal.geometry.selfcal and ptzcal.selfcal: self-calibration of a sweep against synthetic truth."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.errors import DegenerateDataError, InputError
from ptzcal.geometry.selfcal import undistort_normalized
from ptzcal.selfcal import calibrate_matches, read_readings, readings_for
from ptzcal.synth.sweep import HeadErrors, commanded_grid, default_model, make_sweep, overlapping_pairs

SIZE = (640, 480)


HEAD = HeadErrors(0.3, -0.2)


def _sweep(seed=0, noise=0.3, points=25, head=HEAD, zooms=(0.0, 0.5, 1.0)):
    m = default_model(SIZE, (500.0, 1250.0), zoom_steps=3, k1_range=(-0.1, -0.02))
    cmd = commanded_grid(m, zooms, cols=4, rows=3, tilt_center_deg=-8.0, spacing=0.3)
    cmd[:, :2] = np.round(cmd[:, :2])
    s = make_sweep(seed, n_points=points, noise_px=noise, model=m, commanded=cmd, head=head,
                   pairs=overlapping_pairs(m, cmd, head))
    pairs = [(p.first, p.second, p.pts1, p.pts2) for p in s.pairs if len(p.pts1) >= 20]
    return m, s, pairs


@pytest.fixture(scope="module")
def calibrated():
    m, s, pairs = _sweep()
    return m, s, calibrate_matches(pairs, s.device_pan, s.device_tilt, s.zoom, SIZE, holdout=0.2)


def test_undistortion_inverts_opencvs_radial_model():
    rng = np.random.default_rng(0)
    x = rng.uniform(-0.7, 0.7, (1000, 2))
    for k1 in (-0.2, -0.05, 0.0, 0.08):
        xd = x * (1 + k1 * np.sum(x * x, axis=1))[:, None]
        np.testing.assert_allclose(undistort_normalized(xd, np.full(1000, k1)), x, atol=1e-12)


def test_every_parameter_within_its_targets_and_standard_errors(calibrated):
    m, s, res = calibrated
    fit = res.fit
    z = np.array([st.zoom for st in m.zoom_table])
    keep = np.isin(z, fit.obs.steps)
    truth_f = np.array([st.fx for st in m.zoom_table])[keep]
    # targets of issue 14: focal 0.3 %, principal point 2 px, k1 0.01, unit scale 0.05 %, axis errors 0.02 deg;
    # and every error within 3.5 of its standard error (3 SE plus the sampling of 25 comparisons)
    ferr = fit.focal_px - truth_f
    assert np.all(np.abs(ferr) < 3e-3 * truth_f) and np.all(np.abs(ferr) < 3.5 * fit.focal_se_px)
    pp, k1, ppse, k1se = fit.step_values()
    pp_truth = np.array([[st.ox, st.oy] for st in m.zoom_table])[keep]
    k1_truth = np.array([st.distortion[0] for st in m.zoom_table])[keep]
    assert np.all(np.abs(pp - pp_truth) < 2.0) and np.all(np.abs(pp - pp_truth) < 3.5 * ppse)
    assert np.all(np.abs(k1 - k1_truth) < 0.01) and np.all(np.abs(k1 - k1_truth) < 3.5 * k1se)
    for name, value, truth in (("pan_scale", fit.pan_scale, 0.01), ("tilt_scale", fit.tilt_scale, 0.01)):
        err = np.degrees(value) - truth
        assert abs(err) < 5e-4 * truth and abs(err) < 3.5 * np.degrees(fit.se(name)), name
    assert fit.directions == (1, -1)
    for name, value, truth in (("tilt_offset", fit.tilt_offset, 0.0), ("tilt_axis_error", fit.tilt_axis_error, 0.3),
                               ("base_roll", fit.base_roll, -0.2)):
        err = np.degrees(value) - truth
        assert abs(err) < 0.02 and abs(err) < 3.5 * np.degrees(fit.se(name)), name


def test_cross_validation_and_model_file(calibrated, tmp_path):
    from ptzcal.io.camera_files import load_model, write_model

    m, s, res = calibrated
    cv = res.cross_validation
    assert cv["held_out_frames"] and cv["held_out_pairs"] > 0
    for row in cv["per_zoom"]:
        assert row["model_px"] < 0.5 and row["rms_px"] < 1.0  # noise 0.3 px on both frames
    path = tmp_path / "model.yaml"
    write_model(path, res.model("dome"))
    back = load_model(path)
    k = back.intrinsics_at(0.5)
    assert abs(k.fx - m.intrinsics_at(0.5).fx) < 3e-3 * k.fx and abs(k.distortion[0] + 0.06) < 0.01
    assert back.pan_units.direction == 1 and back.tilt_units.direction == -1
    assert abs(back.pan_units.scale_deg_per_unit - 0.01) < 5e-6
    assert back.extra["selfcal"]["pan_offset_gauge"].startswith("fixed at 0")


def test_outlier_matches_in_a_fifth_of_the_frames_stay_within_the_standard_errors(calibrated):
    m, s, res = calibrated
    _, s2, pairs = _sweep()
    rng = np.random.default_rng(3)
    bad_frames = rng.choice(s2.n_frames, s2.n_frames // 5, replace=False)
    noisy = []
    for i, j, p1, p2 in pairs:  # a moving object: 25 % of the matches of a pair with a bad frame move together
        if i in bad_frames or j in bad_frames:
            p2 = p2.copy()
            k = len(p2) // 4
            p2[:k] += rng.uniform(15, 40, 2)
        noisy.append((i, j, p1, p2))
    rob = calibrate_matches(noisy, s2.device_pan, s2.device_tilt, s2.zoom, SIZE, holdout=0).fit
    fit = res.fit
    assert np.all(np.abs(rob.focal_px - fit.focal_px) < 2 * fit.focal_se_px)
    assert abs(rob.tilt_axis_error - fit.tilt_axis_error) < 2 * fit.se("tilt_axis_error")
    assert rob.inliers < rob.matches  # the moving matches were trimmed


def test_refusals(tmp_path):
    m, s, pairs = _sweep(points=30, zooms=(0.0,))
    with pytest.raises(DegenerateDataError, match="do not change|same tilt"):
        calibrate_matches(pairs, s.device_pan, np.zeros_like(s.device_tilt), s.zoom, SIZE, holdout=0)
    bad = tmp_path / "r.txt"
    bad.write_text("file pan tilt zoom\na.png 1 2 3\nb.png 1 2\n")
    with pytest.raises(InputError, match="r.txt:3: expected 4 columns"):
        read_readings(bad)
    bad.write_text("a.png 1 2 3\nb.png 1 x 3\nc.png 0 0 0\n")
    with pytest.raises(InputError, match="r.txt:2: pan, tilt and zoom must be numbers"):
        read_readings(bad)
    good = tmp_path / "g.txt"
    good.write_text("# sweep\nfile pan tilt zoom\na.png 1 2 0\nb.png, 3, 4, 0\nc.png 5 6 1\n")
    r = read_readings(good)
    assert r["b.png"] == (3.0, 4.0, 0.0)
    with pytest.raises(InputError, match="no readings for d.png"):
        readings_for(["x/a.png", "d.png"], r)


def _obs_and_x(seed=2):
    from ptzcal.geometry.selfcal import Observations, layout_for

    m, s, pairs = _sweep(seed=seed, points=20)
    obs = Observations.from_pairs(pairs, s.device_pan, s.device_tilt, s.zoom, SIZE)
    layout = layout_for(obs, True)
    rng = np.random.default_rng(seed)
    x = np.zeros(len(layout.names))
    x[:3] = np.log([500.0, 800.0, 1250.0]) + rng.normal(0, 0.01, 3)
    k = layout.index("pan_scale")
    x[3:k] = rng.normal(0, 1, k - 3) * [3, 1, 3, 1, 0.05, 0.02, 0.01]  # pp (px) and k1 coefficients
    x[k:] = np.radians([0.0101, 0.0099, -8.0, 0.3, -0.2])
    return obs, layout, x


def _central_difference(fn, x, h):
    """d fn / d x[..., k] for each k of the last axis of x."""
    cols = []
    for k in range(x.shape[-1]):
        d = np.zeros_like(x)
        d[..., k] = h[k]
        cols.append((fn(x + d) - fn(x - d)) / (2 * h[k]))
    return np.stack(cols, axis=-1)


def test_analytic_jacobians_match_central_differences():
    from ptzcal.geometry.selfcal import residuals_and_jacobian, residuals_per_match

    obs, layout, x = _obs_and_x()
    d = (1, -1)
    r, J, G = residuals_and_jacobian(layout, x, obs, d)
    np.testing.assert_allclose(r, residuals_per_match(layout, x, obs, d), atol=1e-9)
    h = np.maximum(np.abs(x), 1e-3) * 1e-6
    Jn = _central_difference(lambda v: residuals_per_match(layout, v, obs, d), x, h)
    scale = np.abs(Jn).max(axis=(0, 1))  # per parameter
    assert np.all(np.abs(J - Jn).max(axis=(0, 1)) < 1e-6 * scale), layout.names
    X = np.concatenate([obs.X1, obs.X2], axis=1)
    Gn = _central_difference(lambda v: residuals_per_match(layout, x, obs, d, v[:, :2], v[:, 2:]), X,
                             np.full(4, 1e-4))
    np.testing.assert_allclose(G, Gn, atol=1e-7)


def test_levenberg_marquardt_reaches_scipys_least_squares_minimum():
    """The solver of the fit against scipy.optimize.least_squares (trust region, same soft-L1 loss) from the same
    start: the same minimum to a thousandth of a standard error."""
    from scipy.optimize import least_squares

    from ptzcal.geometry.selfcal import LOSS_SCALE_PX, _solve, residuals_and_jacobian, residuals_per_match

    obs, layout, x = _obs_and_x(seed=3)
    d = (1, -1)
    P = x.size
    for loss in ("soft_l1", "linear"):
        ours = _solve(layout, obs, d, x, loss, 200)
        ref = least_squares(lambda v: residuals_per_match(layout, v, obs, d).ravel(), x, loss=loss,
                            jac=lambda v: residuals_and_jacobian(layout, v, obs, d)[1].reshape(-1, P),
                            f_scale=LOSS_SCALE_PX, x_scale="jac", method="trf", xtol=1e-12, ftol=1e-12)
        J = residuals_and_jacobian(layout, ref.x, obs, d)[1].reshape(-1, P)
        se = np.sqrt(np.diag(np.linalg.inv(J.T @ J))) * 0.3  # 0.3 px noise
        assert ours.converged
        assert np.all(np.abs(ours.x - ref.x) < 1e-3 * se), (loss, layout.names)
