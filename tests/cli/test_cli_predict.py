"""``ptzcal predict``: where pixels go after a move, checked against the sign convention and ``center``."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import yaml

from tests.cli.test_cli_center import OX, OY, write_camera, write_model
from tests.conftest import ROOT


def run(runner, cli, args, **kw):
    return runner.invoke(cli, ["predict", *args], catch_exceptions=False, **kw)


def test_sign_pan_right_moves_scene_left(runner, cli, tmp_path):
    # docs/conventions.md: after panning +10 deg with f = 1000, the old centre is at u = ox - 176.3
    cam = write_camera(tmp_path)
    out = tmp_path / "p.yaml"
    res = run(runner, cli, [str(OX), str(OY), "--intrinsics", cam, "--from", "0", "0", "--to", "10", "0",
                            "-o", str(out)])
    assert res.exit_code == 0, res.stderr
    d = yaml.safe_load(out.read_text())
    assert list(d) == ["u_from", "v_from", "u_to", "v_to", "in_front", "in_view"]
    assert d["u_to"] == pytest.approx(OX - 176.327, abs=1e-3) and d["v_to"] == pytest.approx(OY, abs=1e-9)
    assert d["in_front"] is True and d["in_view"] is True


def test_sign_tilt_up_moves_scene_down(runner, cli, tmp_path):
    cam = write_camera(tmp_path)
    d = yaml.safe_load(run(runner, cli, [str(OX), str(OY), "--intrinsics", cam, "--from", "0", "-5",
                                         "--to", "0", "5"]).stdout)
    assert d["v_to"] == pytest.approx(OY + 1000 * np.tan(np.radians(10)), abs=1e-9)


def test_center_then_predict_lands_on_principal_point(runner, cli, tmp_path, rng):
    cam = write_camera(tmp_path)
    px = rng.uniform([0, 0], [1280, 720], (10, 2))
    table = tmp_path / "px.txt"
    table.write_text("\n".join(f"{u} {v}" for u, v in px))
    aims = json.loads(runner.invoke(cli, ["center", "--pixels", str(table), "--intrinsics", cam, "--pan", "-170",
                                          "--tilt", "35", "--format", "json"]).stdout)
    for a, (u, v) in zip(aims[:3], px[:3], strict=False):  # a few separate runs, one per pose
        res = run(runner, cli, [str(u), str(v), "--intrinsics", cam, "--from", "-170", "35",
                                "--to", repr(a["pan_deg"]), repr(a["tilt_deg"]), "--format", "json"])
        d = json.loads(res.stdout)
        assert d["u_to"] == pytest.approx(OX, abs=1e-6) and d["v_to"] == pytest.approx(OY, abs=1e-6)


def test_pixels_csv_in_view_and_behind(runner, cli, tmp_path):
    cam = write_camera(tmp_path)
    res = run(runner, cli, ["--pixels", "-", "--intrinsics", cam, "--from", "0", "0", "--to", "40", "0",
                            "--format", "csv"], input="640 360\n1280 360\n0 360\n")
    assert res.exit_code == 0, res.stderr
    rows = list(csv.DictReader(res.stdout.splitlines()))
    # pan 40 deg: the centre goes to ox - f tan 40 (off the image); the right edge (32.6 deg) stays in view;
    # the left edge (-32.6 deg, now 72.6 deg to the left) is in front but far outside
    assert [r["in_view"] for r in rows] == ["False", "True", "False"]
    assert float(rows[0]["u_to"]) == pytest.approx(OX - 1000 * np.tan(np.radians(40)), abs=1e-9)
    res = run(runner, cli, ["640", "360", "--intrinsics", cam, "--from", "0", "0", "--to", "180", "0"])
    d = yaml.safe_load(res.stdout)
    assert d["in_front"] is False and d["in_view"] is False and d["u_to"] is None and d["v_to"] is None


def test_in_view_null_without_image_size(runner, cli, tmp_path):
    cam = write_camera(tmp_path, image_size=False)
    res = run(runner, cli, ["640", "360", "--intrinsics", cam, "--from", "0", "0", "--to", "1", "0"])
    assert res.exit_code == 0
    assert yaml.safe_load(res.stdout)["in_view"] is None
    assert "warning" in res.stderr and "no image size" in res.stderr


def test_device_units(runner, cli, tmp_path):
    model = write_model(tmp_path)
    # pan device 0 -> 0.1 is +17 deg; at zoom 0 (f = 1400) the principal point moves to ox - 1400 tan 17
    res = run(runner, cli, ["639.5", "359.5", "--intrinsics", model, "--zoom", "0", "--units", "device",
                            "--from", "0", "1", "--to", "0.1", "1"])
    assert res.exit_code == 0, res.stderr
    d = yaml.safe_load(res.stdout)
    assert d["u_to"] == pytest.approx(639.5 - 1400 * np.tan(np.radians(17)), abs=1e-9)


def test_bad_input(runner, cli, tmp_path):
    cam = write_camera(tmp_path)
    res = run(runner, cli, ["640", "360", "--intrinsics", cam, "--to", "1", "0"])
    assert res.exit_code == 2 and "--from" in res.stderr
    (tmp_path / "px.txt").write_text("1 2 3\n")
    res = run(runner, cli, ["--pixels", str(tmp_path / "px.txt"), "--intrinsics", cam, "--from", "0", "0",
                            "--to", "1", "0"])
    assert res.exit_code == 1 and "px.txt:1: expected 2 columns, got 3" in res.stderr
    res = run(runner, cli, ["640", "nan", "--intrinsics", cam, "--from", "0", "0", "--to", "1", "0"])
    assert res.exit_code == 1 and "non-finite" in res.stderr
    res = run(runner, cli, ["640", "360", "--intrinsics", str(tmp_path / "nope.yaml"), "--from", "0", "0",
                            "--to", "1", "0"])
    assert res.exit_code == 1 and "nope.yaml: file not found" in res.stderr


def test_device_pose_outside_the_device_range_is_refused(runner, cli):
    res = run(runner, cli, ["700", "300", "--intrinsics", str(ROOT / "samples" / "ptz_model.yaml"), "--units", "device",
                            "--from", "0", "-0.5", "--to", "3", "-0.5"])
    assert res.exit_code == 1 and not res.stdout
    assert "key 'ptz.pan.range': --to: device pan 3 is outside the head's device range -1..1" in res.stderr


def test_distortion_in_the_camera_file_is_honoured(runner, cli, tmp_path):
    # issue 11 item 2 (predict side): the pixel is undistorted before the rotation and distorted after, as
    # OpenCV's own model says (cv2.undistortPoints to convergence, then cv2.projectPoints)
    import cv2

    K = np.array([[1000.0, 0, 639.5], [0, 1000, 359.5], [0, 0, 1]])
    D = np.array([-0.265, 0.05, 0.001, -0.0005, 0.0])
    cam = tmp_path / "cam.yaml"
    cam.write_text("image_width: 1280\nimage_height: 720\nintrinsics: {fx: 1000.0, fy: 1000.0, ox: 639.5, "
                   f"oy: 359.5, skew: 0.0}}\ndistortion: {{model: plumb_bob, coefficients: {D.tolist()}}}\n")
    res = runner.invoke(cli, ["predict", "100", "100", "--intrinsics", str(cam), "--from", "0", "0", "--to", "5", "-3"])
    assert res.exit_code == 0, res.stderr
    d = yaml.safe_load(res.stdout)
    x = cv2.undistortPoints(np.array([[[100.0, 100.0]]]), K, D, criteria=(3, 50, 1e-15)).reshape(2)
    a, t = np.radians(5.0), np.radians(-3.0)
    Ry = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    Rx = np.array([[1, 0, 0], [0, np.cos(t), -np.sin(t)], [0, np.sin(t), np.cos(t)]])
    ray = (Ry @ Rx).T @ [x[0], x[1], 1.0]  # B(to)^T B(from) with B(from) = I
    want = cv2.projectPoints(ray.reshape(1, 3), np.zeros(3), np.zeros(3), K, D)[0].reshape(2)
    assert [d["u_to"], d["v_to"]] == pytest.approx(want.tolist(), abs=1e-6)
    # and it differs from the pinhole answer by tens of pixels: the distortion is not dropped
    plain = tmp_path / "plain.yaml"
    plain.write_text(cam.read_text().split("distortion")[0])
    p = yaml.safe_load(runner.invoke(cli, ["predict", "100", "100", "--intrinsics", str(plain), "--from", "0", "0",
                                           "--to", "5", "-3"]).stdout)
    assert abs(p["u_to"] - d["u_to"]) > 10


def test_absurd_poses_are_refused(runner, cli, tmp_path):
    cam = tmp_path / "cam.yaml"
    cam.write_text("intrinsics: {fx: 1000.0, fy: 1000.0, ox: 640.0, oy: 360.0, skew: 0.0}\n")
    res = runner.invoke(cli, ["predict", "100", "100", "--intrinsics", str(cam), "--from", "0", "0", "--to", "0",
                              "1e6"])
    assert res.exit_code == 1 and "--to 1e+06 deg is beyond the physical range of a tilt" in res.stderr
    ok = runner.invoke(cli, ["predict", "100", "100", "--intrinsics", str(cam), "--from", "1e17", "0", "--to", "-80",
                             "0"])  # 1e17 deg is -80 deg exactly: no move
    assert ok.exit_code == 0 and yaml.safe_load(ok.stdout)["u_to"] == pytest.approx(100.0, abs=1e-9)


def test_model_standard_errors_give_the_uncertainty(runner, cli):
    # samples/ptz_model.yaml carries standard errors of its reference intrinsics (fx 0.8, ox 0.6, oy 0.5 px)
    model = str(ROOT / "samples" / "ptz_model.yaml")
    c = yaml.safe_load(runner.invoke(cli, ["center", "639.5", "359.5", "--intrinsics", model, "--tilt", "-45"]).stdout)
    # the principal point's ray moves with ox, oy alone: at tilt -45 its pan error is sigma_ox / (fx cos 45)
    assert c["pan_se_deg"] == pytest.approx(np.degrees(0.6 / 1436.0 / np.cos(np.radians(45))), rel=1e-3)
    assert c["tilt_se_deg"] == pytest.approx(np.degrees(0.5 / 1436.0), rel=1e-3)
    p = yaml.safe_load(runner.invoke(cli, ["predict", "1000", "100", "--intrinsics", model, "--from", "0", "-20",
                                           "--to", "10", "-20"]).stdout)
    assert 0 < p["u_to_se_px"] < 1 and 0 < p["v_to_se_px"] < 1
    # at a zoom whose table steps carry no errors: no uncertainty columns (nothing is made up)
    z = yaml.safe_load(runner.invoke(cli, ["center", "700", "300", "--intrinsics", model, "--zoom", "0.3"]).stdout)
    assert "pan_se_deg" not in z
