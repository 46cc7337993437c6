"""``ptzcal selfcal`` through the CLI on frames rendered from a real photograph: model file, plot, reruns by the
other commands, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import yaml


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    import cv2

    from ptzcal.synth.sweep import HeadErrors, commanded_grid, default_model, make_sweep, render_frames
    from tests.conftest import data_path

    photo = cv2.imread(str(data_path("sf-pair", "San_Francisco_2315.jpg")))
    d = tmp_path_factory.mktemp("selfcal")
    m = default_model((480, 360), (420.0, 700.0), zoom_steps=2, k1_range=(-0.08, -0.03))
    head = HeadErrors(0.3, -0.2)
    cmd = commanded_grid(m, [0.0, 1.0], cols=3, rows=2, tilt_center_deg=-5.0, spacing=0.3)
    cmd[:, :2] = np.round(cmd[:, :2])
    s = make_sweep(0, n_points=1, model=m, commanded=cmd, head=head)
    lines = ["file pan_device tilt_device zoom_device"]
    for i, img in enumerate(render_frames(s, photo, photo_focal_px=1000.0, jpeg_quality=92)):
        cv2.imwrite(str(d / f"f{i:02d}.png"), img)
        lines.append(f"f{i:02d}.png {cmd[i, 0]:g} {cmd[i, 1]:g} {cmd[i, 2]:g}")
    (d / "readings.txt").write_text("\n".join(lines) + "\n")
    return d, m, s


def test_selfcal_writes_a_model_the_other_commands_read(runner, cli, rendered):
    d, m, s = rendered
    frames = sorted(str(p) for p in d.glob("f*.png"))
    model, plot, report = d / "model.yaml", d / "plot.png", d / "report.yaml"
    res = runner.invoke(cli, ["selfcal", *frames, "--readings", str(d / "readings.txt"), "-o", str(model),
                              "--plot", str(plot), "--report", str(report), "--holdout", "0", "--window", "12"])
    assert res.exit_code == 0, res.output
    from ptzcal.io.camera_files import load_model

    fit = load_model(model)
    for z in (0.0, 1.0):  # SIFT on 480x360 JPEG renders: 1 % (the synthetic-match tests hold the tight targets)
        assert abs(fit.intrinsics_at(z).fx / m.intrinsics_at(z).fx - 1) < 0.01
    assert abs(fit.pan_units.scale_deg_per_unit - 0.01) < 1e-4 and fit.tilt_units.direction == -1
    summary = yaml.safe_load(report.read_text())
    assert abs(summary["head_errors"]["tilt_axis_error_deg"] - 0.3) < 0.1
    import cv2

    assert cv2.imread(str(plot)).shape[1] > 600
    for cmd in (["model", "show", str(model)], ["center", "--intrinsics", str(model), "--zoom", "0.5", "100", "80"],
                ["export", str(model), "--format", "opencv", "--zoom", "1"]):
        r = runner.invoke(cli, cmd)
        assert r.exit_code == 0, (cmd, r.output)
    assert abs(load_model(model).head_at(0.5).head_errors[0] - np.radians(0.3)) < np.radians(0.05)  # applied
    shown = runner.invoke(cli, ["model", "show", str(model)]).output
    assert "offset fixed at 0 deg" in shown and "nan" not in shown  # the pan offset is the gauge, not unknown


def test_selfcal_bad_inputs(runner, cli, rendered, tmp_path):
    d, _, _ = rendered
    frames = sorted(str(p) for p in d.glob("f*.png"))
    out = tmp_path / "m.yaml"
    bad = tmp_path / "r.txt"
    bad.write_text("f00.png 0 0 0\nf01.png 1 1 0\nf02.png 2 2 0\n")
    res = runner.invoke(cli, ["selfcal", *frames, "--readings", str(bad), "-o", str(out)])
    assert res.exit_code == 1 and "no readings for" in res.stderr and "r.txt" in res.stderr and not out.exists()
    res = runner.invoke(cli, ["selfcal", frames[0], "--readings", str(bad), "-o", str(out)])
    assert res.exit_code == 2
    res = runner.invoke(cli, ["selfcal", *frames])
    assert res.exit_code == 2 and "--readings" in res.stderr
    res = runner.invoke(cli, ["selfcal", *frames, "--readings", str(d / "readings.txt"), "-o", str(out), "--k2", "on",
                              "--no-distortion"])
    assert res.exit_code == 2 and "--no-distortion" in res.stderr and not out.exists()


def test_plot_is_drawn_without_matplotlib(tmp_path, monkeypatch):
    """--plot draws with OpenCV (ptzcal.drawing), so it works in a base install: with matplotlib unimportable the
    PNG is written, three panels (focal, k1, residuals) side by side, with the curves in colour."""
    import sys

    import cv2

    from ptzcal.selfcal import calibrate_matches, plot_selfcal
    from ptzcal.synth.sweep import commanded_grid, default_model, make_sweep

    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib raises ImportError
    m = default_model((640, 480), (500.0, 1000.0), zoom_steps=2, k1_range=(-0.08, -0.03))
    cmd = commanded_grid(m, [0.0, 1.0], cols=3, rows=2, tilt_center_deg=-5.0, spacing=0.3)
    s = make_sweep(0, n_points=60, noise_px=0.3, model=m, commanded=cmd,
                   pairs=[(i, j) for i in range(12) for j in range(i + 1, 12)])
    res = calibrate_matches([(p.first, p.second, p.pts1, p.pts2) for p in s.pairs if len(p.pts1) >= 20],
                            s.device_pan, s.device_tilt, s.zoom, (640, 480), holdout=0)
    plot_selfcal(res, tmp_path / "p.png")
    img = cv2.imread(str(tmp_path / "p.png"))
    assert img.shape[1] == 3 * 520 and img.shape[0] == 420
    for k in range(3):  # every panel has coloured (not grey) pixels: its curve, bars or histogram
        panel = img[:, 520 * k:520 * (k + 1)].astype(int)
        assert np.sum(np.ptp(panel, axis=2) > 60) > 200, k


def test_refinement_removes_the_detectors_error_against_the_true_rotation(rendered):
    """The matches of the rendered sweep against the truth: the pixel of frame j where the true rotation and lens
    put each match's pixel of frame i. SIFT's matches are off by their localization error (noise and a bias the
    perspective between the views gives the detector); re-measured against the first fit's warp
    (ptzcal.selfcal.refine_matches) they are off by less than 0.4 of that, RMS over all pairs (0.057 against
    0.35 px here), and their mean error per pair (the part that does not average out) by less than 0.6 (0.008
    against 0.026 px)."""
    import cv2

    from ptzcal.geometry.aim import rays_from_pixels
    from ptzcal.geometry.selfcal import Observations, fit_selfcal, initial_guess
    from ptzcal.selfcal import match_sweep, refine_matches
    from ptzcal.synth.sweep import _project

    d, m, s = rendered
    frames = sorted(str(p) for p in d.glob("f*.png"))
    pairs, _, size = match_sweep(frames, window=12)
    obs = Observations.from_pairs(pairs, s.device_pan, s.device_tilt, s.zoom, size)
    refined, info = refine_matches([cv2.imread(f, cv2.IMREAD_GRAYSCALE) for f in frames], pairs,
                                   fit_selfcal(obs, initial_guess(obs)))
    assert info["pairs_refined"] == info["pairs"] and info["matches_refined"] > 0.8 * info["matches"]

    def errors(ps):
        err, bias = [], []
        for i, j, pi, pj in ps:
            truth, _ = _project(s.intrinsics[j], rays_from_pixels(s.intrinsics[i], pi) @ s.bases[i].T @ s.bases[j])
            err.append(pj - truth)
            bias.append(np.linalg.norm(np.mean(pj - truth, axis=0)))
        e = np.concatenate(err)
        return float(np.sqrt(np.mean(np.sum(e * e, axis=1)))), float(np.sqrt(np.mean(np.square(bias))))

    (rms_sift, bias_sift), (rms_lk, bias_lk) = errors(pairs), errors(refined)
    assert rms_lk < 0.4 * rms_sift, (rms_lk, rms_sift)
    assert bias_lk < 0.6 * bias_sift, (bias_lk, bias_sift)
