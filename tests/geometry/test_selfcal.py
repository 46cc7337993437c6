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
    layout = layout_for(obs, True, k2=True, aspect=True)
    rng = np.random.default_rng(seed)
    x = np.zeros(len(layout.names))
    x[:3] = np.log([500.0, 800.0, 1250.0]) + rng.normal(0, 0.01, 3)
    k = layout.index("pan_scale")
    # pp (px), k1, k2 coefficients and the log aspect
    x[3:k] = rng.normal(0, 1, k - 3) * [3, 1, 3, 1, 0.05, 0.02, 0.01, 0.02, 0.01, 0.01]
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
    h = np.maximum(np.abs(x), 1e-3) * 1e-4  # roundoff ~ 1e-12 / h, truncation ~ h^2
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


def _tracked_sweep(rng, n_points=400, noise_px=0.5, bias_px=0.0):
    """A sweep whose matches share detections, as features detected once per frame and matched to every
    overlapping neighbour: scene directions projected into each frame with noise per (frame, point), the pairs'
    matches the points both frames see. With ``bias_px``, every point is also located with a bias of its own at
    each zoom step (Gaussian, that standard deviation per coordinate), the same in every frame of that step: a
    detector pulled by the point's texture, which the noise model does not know. Returns the model, the readings
    and the pairs."""
    from ptzcal.synth.sweep import _project

    m = default_model(SIZE, (500.0, 800.0), zoom_steps=2, k1_range=(-0.08, -0.03))
    cmd = commanded_grid(m, [0.0, 1.0], cols=3, rows=3, tilt_center_deg=-5.0, spacing=0.3)
    cmd[:, :2] = np.round(cmd[:, :2])
    bases = HEAD.bases(m.pan_units.deg_from_device(cmd[:, 0]), m.tilt_units.deg_from_device(cmd[:, 1]))
    ks = [m.intrinsics_at(z) for z in cmd[:, 2]]
    k = rng.integers(0, len(cmd), n_points)
    d = np.column_stack([rng.uniform(-0.5, 0.5, (n_points, 2)), np.ones(n_points)])
    scene = np.einsum("nij,nj->ni", bases[k], d)  # directions in the base frame
    seen = [_project(ki, scene @ B) for ki, B in zip(ks, bases, strict=True)]  # camera rays: B^T d
    steps = np.unique(cmd[:, 2], return_inverse=True)[1]
    bias = rng.normal(0, bias_px, (steps.max() + 1, n_points, 2)) if bias_px else np.zeros((steps.max() + 1, 1, 2))
    noisy = [x + rng.normal(0, noise_px, x.shape) + bias[s] for (x, _), s in zip(seen, steps, strict=True)]
    pairs = []
    for i, j in overlapping_pairs(m, cmd, HEAD):
        both = seen[i][1] & seen[j][1]
        if both.sum() >= 20:
            pairs.append((i, j, noisy[i][both], noisy[j][both]))
    return m, cmd, pairs


def test_standard_errors_stay_honest_when_matches_share_detections():
    """Monte Carlo (12 sweeps): a point seen in several frames enters several pairs with the same detection error.
    The spread of the errors in units of the reported standard errors is 1 (0.65..1.35 for 12 trials, the z-scores
    of focal lengths, unit scales and head errors pooled; 0.97 over 20); counting every match as independent (the
    sandwich per match, as before) gives 1.61 on the same 20 sweeps."""
    from ptzcal.geometry.selfcal import Observations, fit_selfcal, initial_guess

    rng = np.random.default_rng(11)
    z = []
    for _ in range(12):
        m, cmd, pairs = _tracked_sweep(rng)
        obs = Observations.from_pairs(pairs, cmd[:, 0], cmd[:, 1], cmd[:, 2], SIZE)
        assert np.mean(np.bincount(obs.detection.ravel())) > 2  # shared detections indeed
        fit = fit_selfcal(obs, initial_guess(obs))
        truth_f = np.array([m.intrinsics_at(s).fx for s in obs.steps])
        z += list((fit.focal_px - truth_f) / fit.focal_se_px)
        z += [(np.degrees(fit.pan_scale) - 0.01) / np.degrees(fit.se("pan_scale")),
              (np.degrees(fit.tilt_scale) - 0.01) / np.degrees(fit.se("tilt_scale")),
              (np.degrees(fit.tilt_axis_error) - 0.3) / np.degrees(fit.se("tilt_axis_error")),
              (np.degrees(fit.base_roll) + 0.2) / np.degrees(fit.se("base_roll"))]
        assert np.all(fit.se_inflation() < 1.1)  # noise only: the model-error term adds nothing (or its sampling)
    spread = float(np.sqrt(np.mean(np.square(z))))
    assert 0.65 < spread < 1.35, spread


def test_standard_errors_grow_with_an_error_shared_by_a_scene_point():
    """Monte Carlo (12 sweeps): every scene point is located with a bias of its own at each zoom step (1 px, the
    same in every frame of that step; 0.2 px noise), as a detector pulled by the point's texture. The noise model
    does not know it: the principal point's drift with zoom scatters 1.24x its noise-only standard error here. The
    standard errors used (the track-clustered excess, geometry.selfcal._covariance) grow where it shows: the
    scatter is 0.97 of them (within 0.75..1.25; the sampling of 12 trials is about +-0.15)."""
    from ptzcal.geometry.selfcal import Observations, fit_selfcal, initial_guess

    rng = np.random.default_rng(7)
    x, se, se_noise = [], [], []
    for _ in range(12):
        m, cmd, pairs = _tracked_sweep(rng, noise_px=0.2, bias_px=1.0)
        obs = Observations.from_pairs(pairs, cmd[:, 0], cmd[:, 1], cmd[:, 2], SIZE)
        fit = fit_selfcal(obs, initial_guess(obs), k2=False)
        k = [fit.layout.index("ox[1]"), fit.layout.index("oy[1]")]
        x.append(fit.x[k])
        se.append(np.sqrt(np.diag(fit.covariance)[k]))
        se_noise.append(np.sqrt(np.diag(fit.noise_covariance)[k]))
    scatter = np.sqrt(np.mean(np.var(np.array(x), axis=0, ddof=1)))
    noise_ratio = scatter / np.sqrt(np.mean(np.square(se_noise)))
    ratio = scatter / np.sqrt(np.mean(np.square(se)))
    assert noise_ratio > 1.15, noise_ratio  # the noise model alone is overconfident here
    assert 0.75 < ratio < 1.25, ratio


def _sweep_of(model, seed=0):
    cmd = commanded_grid(model, (0.0, 0.5, 1.0), cols=4, rows=3, tilt_center_deg=-8.0, spacing=0.3)
    cmd[:, :2] = np.round(cmd[:, :2])
    s = make_sweep(seed, n_points=25, noise_px=0.3, model=model, commanded=cmd, head=HEAD,
                   pairs=overlapping_pairs(model, cmd, HEAD))
    return s, [(p.first, p.second, p.pts1, p.pts2) for p in s.pairs if len(p.pts1) >= 20]


def _lens_model(k2_wide: float, aspect: float):
    """The tests' camera with k2 going linearly from ``k2_wide`` (zoom 0) to 0 (zoom 1) and fy = aspect fx."""
    from ptzcal.model import PTZModel, ZoomStep

    base = default_model(SIZE, (500.0, 1250.0), zoom_steps=3, k1_range=(-0.1, -0.02))
    steps = tuple(ZoomStep(st.zoom, st.fx, st.fx * aspect, st.ox, st.oy, distortion_model="plumb_bob",
                           distortion=(st.distortion[0], float(k2), 0.0, 0.0, 0.0))
                  for st, k2 in zip(base.zoom_table, np.linspace(k2_wide, 0.0, 3), strict=True))
    return PTZModel(camera_name="lens", image_width=SIZE[0], image_height=SIZE[1], zoom_table=steps,
                    pan_units=base.pan_units, tilt_units=base.tilt_units)


def test_k2_is_fitted_when_the_lens_has_it():
    """k2 0.06 -> 0 over the zoom range: the Wald test keeps k2 (p < 0.01), every k2 within 3.5 SE and the wide
    one within 0.005, focal lengths within 0.3 % and 3.5 SE; the model file carries k2 and its SE."""
    m = _lens_model(0.06, 1.0)
    s, pairs = _sweep_of(m)
    res = calibrate_matches(pairs, s.device_pan, s.device_tilt, s.zoom, SIZE, holdout=0)
    fit = res.fit
    assert fit.layout.k2 and fit.k2_test["used"] and fit.k2_test["p_value"] < 0.01
    k2, k2se = fit.k2_values()
    truth = np.array([st.distortion[1] for st in m.zoom_table])
    assert abs(k2[0] - truth[0]) < 0.005 and np.all(np.abs(k2 - truth) < 3.5 * k2se), (k2, k2se)
    tf = np.array([st.fx for st in m.zoom_table])
    assert np.all(np.abs(fit.focal_px - tf) < 3e-3 * tf) and np.all(np.abs(fit.focal_px - tf) < 3.5 * fit.focal_se_px)
    step = res.model().zoom_table[0]
    assert step.distortion[1] == pytest.approx(k2[0]) and step.extra["standard_errors"]["k2"] > 0
    assert "the data support it" in res.summary()["distortion"]


def test_fy_different_from_fx_and_k2_left_out_when_the_data_do_not_support_it():
    """fy = 1.02 fx and no k2: with the aspect option fy / fx within 0.002 and 3.5 SE, focal lengths within 0.3 %;
    the Wald test leaves k2 out (k2 = 0 in the model file, and the report says why). Square pixels stay the
    default: the fit without the option has no aspect parameter."""
    m = _lens_model(0.0, 1.02)
    s, pairs = _sweep_of(m, seed=1)
    res = calibrate_matches(pairs, s.device_pan, s.device_tilt, s.zoom, SIZE, holdout=0, aspect=True)
    fit = res.fit
    k = fit.layout.index("log_aspect")
    se = fit.aspect * np.sqrt(fit.covariance[k, k])
    assert abs(fit.aspect - 1.02) < 0.002 and abs(fit.aspect - 1.02) < 3.5 * se
    tf = np.array([st.fx for st in m.zoom_table])
    assert np.all(np.abs(fit.focal_px - tf) < 3e-3 * tf)
    assert not fit.layout.k2 and not fit.k2_test["used"]
    model = res.model()
    assert all(st.distortion[1] == 0.0 for st in model.zoom_table)
    assert all(st.fy == pytest.approx(1.02 * st.fx, rel=2e-3) for st in model.zoom_table)
    assert "k2 = 0: the data do not support it" in res.summary()["distortion"]
    assert "fy / fx" in res.summary()["pixels"]
    from ptzcal.geometry.selfcal import Observations, layout_for

    assert "log_aspect" not in layout_for(Observations.from_pairs(pairs, s.device_pan, s.device_tilt, s.zoom,
                                                                  SIZE)).names


def test_cross_validation_trims_a_wrong_pair_of_a_held_out_frame():
    """A held-out frame's pair matched on the wrong place (every match 40 px off, as repeated structure does): the
    held-out aiming error stays the model's (< 0.5 px) and the row says its matches were trimmed."""
    m, s, pairs = _sweep(seed=4)
    k = next(n for n, p in enumerate(pairs) if 2 in p[:2])  # frame 2 is held out (every 5th from the 3rd)
    i, j, p1, p2 = pairs[k]
    pairs[k] = (i, j, p1, p2 + 40.0)
    res = calibrate_matches(pairs, s.device_pan, s.device_tilt, s.zoom, SIZE, holdout=0.2)
    rows = res.cross_validation["per_zoom"]
    assert all(r["model_px"] < 0.5 for r in rows)
    assert sum(r["matches"] - r["inliers"] for r in rows) >= len(p1)


def test_distortion_the_narrow_field_cannot_see_is_written_as_zero_with_its_standard_error(tmp_path):
    """1x-10x (f 500..5000 px, 640x480: a 9 deg diagonal at the tele end), k1 -0.10 at the wide end to -0.01 at the
    tele end. The wide and middle steps see the distortion (|k1| >= 3 SE) and carry the fit's k1 (within 0.01 of the
    truth); the tele step, where any plausible k1 moves the image corner by a fraction of a pixel, does not: the
    model file carries k1 = 0 with the fit's standard error (the truth within 3 of it, and the fitted k1 it drops
    within 3 of the truth), says why, and the change in the corner pixel it reports is OpenCV's projection of the
    image corner with the fitted k1 against k1 = 0 (below 0.5 px)."""
    import cv2

    from ptzcal.io.camera_files import load_model, write_model

    m = default_model(SIZE, (500.0, 5000.0), zoom_steps=3, k1_range=(-0.1, -0.01))
    s, pairs = _sweep_of(m)
    res = calibrate_matches(pairs, s.device_pan, s.device_tilt, s.zoom, SIZE, holdout=0, k2=False)
    rows = res.summary()["distortion_by_zoom"]
    truth = [st.distortion[0] for st in m.zoom_table]
    assert [r["seen"] for r in rows] == [True, True, False], rows
    for r, t in zip(rows[:2], truth[:2], strict=True):
        assert abs(r["k1"] - t) < 0.01 and abs(r["k1"] - t) < 3.5 * r["k1_se"]
    tele = rows[2]
    assert tele["k1"] == 0.0 and abs(truth[2]) < 3 * tele["k1_se"]
    assert abs(tele["fitted_k1"] - truth[2]) < 3 * tele["k1_se"], (tele["fitted_k1"], truth[2], tele["k1_se"])
    f = res.fit.focal_px[2]
    corner = np.array([[[SIZE[0] / 2 / f, SIZE[1] / 2 / f, 1.0]]])  # the image corner, principal point at the centre
    K = np.array([[f, 0.0, SIZE[0] / 2], [0.0, f, SIZE[1] / 2], [0.0, 0.0, 1.0]])
    seen_at = [cv2.projectPoints(corner, np.zeros(3), np.zeros(3), K, np.array([k1, 0.0, 0.0, 0.0]))[0].ravel()
               for k1 in (tele["fitted_k1"], 0.0)]
    change = float(np.linalg.norm(seen_at[0] - seen_at[1]))
    assert tele["corner_change_px"] == pytest.approx(change, rel=1e-6) and change < 0.5, (tele, change)
    assert "not seen" in tele["note"]
    path = tmp_path / "model.yaml"
    write_model(path, res.model("dome"))
    back = load_model(path)
    assert back.zoom_table[2].distortion[0] == 0.0 and back.zoom_table[0].distortion[0] == rows[0]["k1"]
    assert back.zoom_table[2].extra["standard_errors"]["k1"] == tele["k1_se"]
