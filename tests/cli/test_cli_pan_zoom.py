"""``ptzcal pan --zoom-changed`` and ``pan --intrinsics MODEL --zoom Z1,Z2`` through the CLI, against sweep truth."""

from __future__ import annotations

import yaml


def _sweep(runner, cli, tmp_path, *extra):
    out, model = tmp_path / "truth.yaml", tmp_path / "model.yaml"
    res = runner.invoke(cli, ["synth", "sweep", "--seed", "4", "--frames", "2", "--zoom", "0,0.5", "--points", "300",
                              "--noise", "0.2", "--size", "1280x720", "--focal-range", "900,2700",
                              "--pan-range", "0,4", "--tilt-range", "-6,-4", "--matches", str(tmp_path / "m"),
                              "--model-out", str(model), "-o", str(out), *extra])
    assert res.exit_code == 0, res.output
    return yaml.safe_load(out.read_text()), str(tmp_path / "m_00_01.txt"), str(model)


def test_zoom_changed_outputs_a_focal_per_image(runner, cli, tmp_path):
    truth, matches, _ = _sweep(runner, cli, tmp_path)
    out = tmp_path / "fit.yaml"
    res = runner.invoke(cli, ["pan", "--matches", matches, "--image-size", "1280x720", "--zoom-changed", "--tilt",
                              str(truth["frames"][0]["tilt_deg"]), "-o", str(out)])
    assert res.exit_code == 0, res.output
    fit = yaml.safe_load(out.read_text())
    assert fit["zoom_changed"] and fit["focal_estimated"] and len(fit["images"]) == 2
    for row, frame in zip(fit["images"], truth["frames"], strict=True):
        # the principal point drifts 1.5 px at zoom 0.5 (the fit assumes the image centre): 4 SE + 0.3 %
        assert abs(row["focal_px"] - frame["intrinsics"]["fx"]) < 4 * row["focal_px_se"] + 3e-3 * row["focal_px"]
    # the unmodelled 1.5 px principal-point drift turns the view by about 1.5 / 1560 rad = 0.055 deg
    assert abs(fit["pan_deg"] - truth["pairs"][0]["pan_deg"]) < 0.08
    # with the model's principal points (and distortion) at the zoom readings, the focal lengths still estimated
    res = runner.invoke(cli, ["pan", "--matches", matches, "--intrinsics", str(tmp_path / "model.yaml"), "--zoom",
                              "0,0.5", "--zoom-changed", "--tilt", str(truth["frames"][0]["tilt_deg"])])
    assert res.exit_code == 0, res.output
    fit = yaml.safe_load(res.stdout)
    for row, frame in zip(fit["images"], truth["frames"], strict=True):
        assert abs(row["focal_px"] - frame["intrinsics"]["fx"]) < 4 * row["focal_px_se"]
        assert row["principal_point"] == [frame["intrinsics"]["ox"], frame["intrinsics"]["oy"]]
    assert abs(fit["pan_deg"] - truth["pairs"][0]["pan_deg"]) < 4 * fit["standard_errors"]["pan_deg"]


def test_known_zoom_readings_use_the_model(runner, cli, tmp_path):
    truth, matches, model = _sweep(runner, cli, tmp_path)
    res = runner.invoke(cli, ["pan", "--matches", matches, "--intrinsics", model, "--zoom", "0,0.5", "--tilt",
                              str(truth["frames"][0]["tilt_deg"])])
    assert res.exit_code == 0, res.output
    fit = yaml.safe_load(res.stdout)
    assert fit["focal_estimated"] is False
    assert [r["focal_px"] for r in fit["images"]] == [f["intrinsics"]["fx"] for f in truth["frames"]]
    assert abs(fit["pan_deg"] - truth["pairs"][0]["pan_deg"]) < 2e-3
    assert abs(fit["tilt_deg"] - truth["pairs"][0]["tilt_deg"]) < 2e-3


def test_one_focal_refusal_names_the_zoom(runner, cli, tmp_path):
    _, matches, _ = _sweep(runner, cli, tmp_path)
    res = runner.invoke(cli, ["pan", "--matches", matches, "--image-size", "1280x720"])
    assert res.exit_code == 1 and "rotation model leaves" in res.stderr and "--zoom-changed" in res.stderr


def test_zoom_usage_errors(runner, cli, tmp_path):
    _, matches, model = _sweep(runner, cli, tmp_path)
    base = ["pan", "--matches", matches, "--image-size", "1280x720"]
    for extra, what in ((["--zoom-changed", "--focal", "900"], "--focal"),
                        (["--zoom", "0,0.5"], "--intrinsics"),
                        (["--intrinsics", model, "--zoom", "0,0.5,1"], "one zoom value per image"),
                        (["--zoom", "a,b", "--intrinsics", model], "zoom")):
        res = runner.invoke(cli, base + extra)
        assert res.exit_code == 2 and what in res.stderr, (extra, res.stderr)


def test_zoom_changed_images_are_matched_by_lucas_kanade(runner, cli, tmp_path, shared_data):
    """Two rendered frames of a real photograph (zoom 1x to 1.5x) through the CLI: lk matches, the model's principal
    points, both focal lengths, their ratio with its standard error, and the angles against the truth."""
    import cv2

    from ptzcal.io.camera_files import write_model
    from ptzcal.synth.pair import ZoomPairScene, render_zoom_pair

    s, model, frames = render_zoom_pair(cv2.imread(str(shared_data("sf-pair", "San_Francisco_2315.jpg"))), 1.0)
    names = [str(tmp_path / f"z{k}.png") for k in (1, 2)]
    for name, frame in zip(names, frames, strict=True):
        cv2.imwrite(name, frame)
    write_model(str(tmp_path / "m.yaml"), model)
    out = tmp_path / "fit.yaml"
    res = runner.invoke(cli, ["pan", *names, "--intrinsics", str(tmp_path / "m.yaml"), "--zoom", "0,1",
                              "--zoom-changed", "--tilt", repr(float(s.tilt_deg[0])), "-o", str(out)])
    assert res.exit_code == 0, res.output
    fit = yaml.safe_load(out.read_text())
    assert fit["features"].startswith("lk") and not fit.get("warnings")
    for row, k in zip(fit["images"], s.intrinsics, strict=True):
        # 4 SE and 0.02 % (measured 0.0005 %, SE 0.003 %)
        assert abs(row["focal_px"] - k.fx) < min(4 * row["focal_px_se"], 2e-4 * k.fx)
    row = fit["images"][1]
    assert abs(row["focal_ratio"] - ZoomPairScene().ratio) < 4 * row["focal_ratio_se"] and row["focal_ratio_se"] < 1e-5
    assert abs(fit["pan_deg"] - s.pairs[0].pan_deg) < 1e-3 and abs(fit["tilt_deg"] - s.pairs[0].tilt_deg) < 1e-3
    # the same pair with the principal points assumed at the image centres (6 and 3 px off): a warning says so
    res = runner.invoke(cli, ["pan", *names, "--zoom-changed", "--tilt", repr(float(s.tilt_deg[0]))])
    assert res.exit_code == 0 and "free homography leaves" in res.stderr and "principal" in res.stderr
