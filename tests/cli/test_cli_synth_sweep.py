"""``ptzcal synth sweep`` through the CLI: truth file, matches files, model file, rendered frames, bad input."""

from __future__ import annotations

import numpy as np
import yaml

from ptzcal.io.camera_files import load_model
from ptzcal.io.images import read_matches


def test_sweep_writes_truth_matches_and_model(runner, cli, tmp_path):
    out, prefix, model = tmp_path / "sweep.yaml", str(tmp_path / "m"), tmp_path / "model.yaml"
    res = runner.invoke(cli, ["synth", "sweep", "--seed", "3", "--frames", "4", "--points", "30", "--zoom", "0,1",
                              "-o", str(out), "--matches", prefix, "--model-out", str(model)])
    assert res.exit_code == 0, res.output
    truth = yaml.safe_load(out.read_text())
    assert truth["frames_count"] == 4 and len(truth["frames"]) == 4 and len(truth["pairs"]) == 3
    f = truth["frames"]
    assert [x["zoom"] for x in f] == [0.0, 0.0, 1.0, 1.0]
    assert f[0]["intrinsics"]["fx"] == 1400.0 and f[3]["intrinsics"]["fx"] == 4200.0
    m = load_model(model)
    for x in f:  # the angles are the model's unit mappings of the commanded device values
        assert abs(m.pan_units.deg_from_device(x["device_pan"]) - x["pan_deg"]) < 1e-12
        assert abs(m.tilt_units.deg_from_device(x["device_tilt"]) - x["tilt_deg"]) < 1e-12
    pair = truth["pairs"][0]
    assert abs(pair["pan_deg"] - (f[1]["pan_deg"] - f[0]["pan_deg"])) < 1e-12
    p1, p2 = read_matches(pair["matches_file"])
    assert p1.shape == (30, 2) and pair["matches"] == 30
    assert np.all(p2[:, 0] < p1[:, 0] + 3)  # panned right (+13 deg): the scene moved left


def test_sweep_commands_file_and_render(runner, cli, tmp_path):
    import cv2

    cmds = tmp_path / "cmds.txt"
    cmds.write_text("device_pan device_tilt zoom\n-250 0 0\n-50 0 0\n")
    photo = tmp_path / "photo.png"
    cv2.imwrite(str(photo), (np.random.default_rng(0).random((120, 160, 3)) * 255).astype(np.uint8))
    (tmp_path / "r").mkdir()
    res = runner.invoke(cli, ["synth", "sweep", "--commands", str(cmds), "--size", "160x120", "--focal-range",
                              "150,300", "--photo", str(photo), "--render", str(tmp_path / "r")])
    assert res.exit_code == 0, res.output
    truth = yaml.safe_load(res.stdout)
    assert [x["pan_deg"] for x in truth["frames"]] == [0.0, 2.0]
    img0 = cv2.imread(truth["frames"][0]["image"])
    # frame 0 is the photo's own pose and focal: the photo comes back (bilinear resampling at integer shifts)
    assert np.abs(img0.astype(int) - cv2.imread(str(photo)).astype(int)).max() <= 1


def test_sweep_bad_inputs(runner, cli, tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("1 2\n3 4\n")
    res = runner.invoke(cli, ["synth", "sweep", "--commands", str(bad)])
    assert res.exit_code == 1 and "bad.txt" in res.stderr and "expected 3 columns" in res.stderr
    far = tmp_path / "far.txt"
    far.write_text("0 0 0\n99999 0 0\n")
    out = tmp_path / "never.yaml"
    res = runner.invoke(cli, ["synth", "sweep", "--commands", str(far), "-o", str(out)])
    assert res.exit_code == 1 and "outside the head's range" in res.stderr and not out.exists()
    res = runner.invoke(cli, ["synth", "sweep", "--photo", "x.png"])
    assert res.exit_code == 2 and "--render" in res.stderr
    res = runner.invoke(cli, ["synth", "sweep", "--size", "10x10"])
    assert res.exit_code == 2


def test_sweep_follows_a_recorded_trajectory(runner, cli, shared_data):
    seq = shared_data("ptz-basketball", "seq2.txt")
    res = runner.invoke(cli, ["synth", "sweep", "--trajectory", str(seq), "--frames", "5", "--points", "10"])
    assert res.exit_code == 0, res.output
    truth = yaml.safe_load(res.stdout)
    assert abs(truth["frames"][0]["pan_deg"] - 32.766866) < 1e-9  # the first row of seq2.txt
    assert abs(truth["frames"][0]["intrinsics"]["fx"] - 1786.352292) < 1e-3


def test_sweep_distortion_head_errors_jpeg_occluders(runner, cli, tmp_path):
    import cv2

    photo = tmp_path / "photo.png"
    rng = np.random.default_rng(1)
    cv2.imwrite(str(photo), cv2.GaussianBlur((rng.random((240, 320, 3)) * 255).astype(np.uint8), (0, 0), 1.5))
    (tmp_path / "r").mkdir()
    out, model = tmp_path / "t.yaml", tmp_path / "m.yaml"
    res = runner.invoke(cli, ["synth", "sweep", "--frames", "5", "--size", "320x240", "--focal-range", "300,900",
                              "--zoom", "0,1", "--k1", "-0.2,-0.02", "--tilt-axis-error", "0.3", "--base-roll",
                              "-0.5", "--photo", str(photo), "--render", str(tmp_path / "r"), "--jpeg-quality", "70",
                              "--occluders", "0.4", "--model-out", str(model), "-o", str(out)])
    assert res.exit_code == 0, res.output
    truth = yaml.safe_load(out.read_text())
    assert truth["head_errors"] == {"tilt_axis_error_deg": 0.3, "base_roll_deg": -0.5}
    assert truth["frames"][0]["distortion"]["coefficients"][0] == -0.2
    assert truth["render"]["jpeg_quality"] == 70 and len(truth["render"]["occluded_frames"]) == 2
    B = np.array(truth["frames"][1]["base_from_camera"])
    np.testing.assert_allclose(B @ B.T, np.eye(3), atol=1e-12)
    m = load_model(model)  # the model file carries the distortion of every zoom step
    assert abs(m.intrinsics_at(1.0).distortion[0] + 0.02) < 1e-12
    assert cv2.imread(truth["frames"][4]["image"]).shape == (240, 320, 3)


def test_sweep_new_options_usage(runner, cli, tmp_path):
    res = runner.invoke(cli, ["synth", "sweep", "--jpeg-quality", "50"])
    assert res.exit_code == 2 and "--render" in res.stderr
    m = tmp_path / "m.yaml"
    assert runner.invoke(cli, ["synth", "sweep", "--model-out", str(m), "-o", str(tmp_path / "t.yaml")]).exit_code == 0
    res = runner.invoke(cli, ["synth", "sweep", "--model", str(m), "--k1", "-0.1,0"])
    assert res.exit_code == 2 and "--k1" in res.stderr
    res = runner.invoke(cli, ["synth", "sweep", "--base-roll", "40"])
    assert res.exit_code == 1 and "base roll" in res.stderr
