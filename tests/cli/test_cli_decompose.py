"""``ptzcal decompose`` through click's CliRunner: outputs, options, stdin, and every bad input."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import yaml

from ptzcal.geometry.rotations import base_from_camera
from ptzcal.io.camera_files import load_intrinsics

K = np.array([[900.0, 0, 320], [0, 950, 240], [0, 0, 1]])
R = base_from_camera(0.3, -0.1).T
C = np.array([0.5, -0.2, -6.0])
T = -R @ C
P = K @ np.hstack([R, T[:, None]])


def rows(M):
    return "\n".join(" ".join(f"{v:.17g}" for v in r) for r in M) + "\n"


def run(runner, cli, args, input=None):
    return runner.invoke(cli, ["decompose", *args], input=input)


def check_truth(out, fy=950.0):
    assert abs(out["intrinsics"]["fx"] - 900) < 1e-9 and abs(out["intrinsics"]["fy"] - fy) < 1e-9
    assert abs(out["intrinsics"]["ox"] - 320) < 1e-9 and abs(out["intrinsics"]["oy"] - 240) < 1e-9
    assert np.allclose(out["rotation"], R, atol=1e-12)
    assert np.allclose(out["translation"], T, atol=1e-12)
    assert np.allclose(out["camera_center"], C, atol=1e-12)


def test_text_matrix_to_yaml_on_stdout(runner, cli, tmp_path):
    f = tmp_path / "cam.P"
    f.write_text(rows(-4.0 * P))
    res = run(runner, cli, [str(f)])
    assert res.exit_code == 0, res.stderr
    out = yaml.safe_load(res.stdout)
    check_truth(out)
    assert out["sign_rule"] == "origin" and out["handedness"] == "right" and out["method"] == "trucco"
    assert out["orientation"]["world_up"] == "z"
    assert set(out) >= {"rotation_vector", "orthogonality_error"} and "image_width" not in out


def test_output_file_json_and_image_size_readable_as_intrinsics(runner, cli, tmp_path):
    f = tmp_path / "cam.yaml"
    f.write_text(yaml.safe_dump({"camera_matrix": P.tolist()}))
    o = tmp_path / "decomposed.json"
    res = run(runner, cli, [str(f), "-o", str(o), "--format", "json", "--image-size", "640x480", "--method", "rq"])
    assert res.exit_code == 0, res.stderr
    assert res.stdout == ""
    out = json.loads(o.read_text())
    check_truth(out)
    assert (out["image_width"], out["image_height"], out["method"]) == (640, 480, "rq")
    intr = load_intrinsics(o)  # later commands read decompose output as an --intrinsics file
    assert intr.image_size == (640, 480) and np.allclose(intr.K, K)


def test_stdin_and_points_centroid_choose_the_sign(runner, cli):
    # world origin behind the camera; estimate's points_centroid is in front
    C2 = C + 20.0 * R[2]
    P2 = K @ np.hstack([R, (-R @ C2)[:, None]])
    text = yaml.safe_dump({"camera_matrix": (-P2).tolist(), "points_centroid": (C2 + 3 * R[2]).tolist()})
    res = run(runner, cli, ["-"], input=text)
    assert res.exit_code == 0, res.stderr
    out = yaml.safe_load(res.stdout)
    assert out["sign_rule"] == "points" and out["handedness"] == "right"
    assert np.allclose(out["rotation"], R, atol=1e-12) and np.allclose(out["camera_center"], C2, atol=1e-9)
    # the same matrix without points: the origin rule is fooled, and says which rule it used
    res = run(runner, cli, ["-"], input=rows(-P2))
    out = yaml.safe_load(res.stdout)
    assert out["sign_rule"] == "origin" and out["handedness"] == "left"


def test_points_file_option(runner, cli, tmp_path):
    C2 = C + 20.0 * R[2]
    P2 = K @ np.hstack([R, (-R @ C2)[:, None]])
    f = tmp_path / "cam.txt"
    f.write_text(rows(P2))
    pts = tmp_path / "pts.txt"
    X = C2 + np.array([[0, 0, 0], [0.1, 0.2, 0.3]]) + 4 * R[2]
    pts.write_text("X Y Z u v\n" + "\n".join(f"{x} {y} {z} 1 2" for x, y, z in X) + "\n")
    res = run(runner, cli, [str(f), "--points", str(pts)])
    assert res.exit_code == 0, res.stderr
    out = yaml.safe_load(res.stdout)
    assert out["sign_rule"] == "points" and np.allclose(out["rotation"], R, atol=1e-12)


def test_world_up_and_mirrored_axes(runner, cli, tmp_path):
    Km = K.copy()
    Km[1, 1] = -950.0  # v pointing up
    f = tmp_path / "cam.txt"
    f.write_text(rows(Km @ np.hstack([R, T[:, None]])))
    res = run(runner, cli, [str(f), "--world-up", "-y"])
    assert res.exit_code == 0, res.stderr
    out = yaml.safe_load(res.stdout)
    check_truth(out, fy=-950.0)
    assert out["handedness"] == "left"
    # world = the head's base frame: the head's pan/tilt come back (R = B(0.3, -0.1)^T)
    o = out["orientation"]
    assert o["world_up"] == "-y" and abs(o["pan_deg"] - np.degrees(0.3)) < 1e-9
    assert abs(o["tilt_deg"] - np.degrees(-0.1)) < 1e-9 and abs(o["roll_deg"]) < 1e-9


def test_help_states_the_orientation_rule(runner, cli):
    res = run(runner, cli, ["--help"])
    assert res.exit_code == 0
    text = " ".join(res.stdout.split())
    assert "positive looking up" in text and "clockwise seen from above" in text and "0 along +Y" in text


@pytest.mark.parametrize("content, msg", [
    ("1 2 3 4\n5 6 7 8\n", "expected 3 rows of 4 numbers"),
    ("1 2 3\n4 5 6\n7 8 9\n", "expected 4 columns"),
    ("1 2 3 4\n2 4 6 8\n0 0 1 1\n", "rank < 3"),
    ("1 0 0 0\n0 1 0 0\n1 1 0 1\n", "singular"),
    ("1 0 0 0\n0 1 0 0\n0 0 0 1\n", "third row"),
    ("1 2 3 4\n5 6 7 8\n9 10 11 nan\n", "non-finite"),
    ("1 2 3 4\n5 6 7 8\n9 10 11 zz\n", "not a number"),
    ("camera_matrix: [[1, 2\n", "cannot parse YAML"),
    ("method: dlt\n", "key 'camera_matrix': missing key"),
    ("camera_matrix: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n", r"must have shape (3, 4)"),
])
def test_bad_inputs_exit_1_with_one_line_naming_the_file(runner, cli, tmp_path, content, msg):
    f = tmp_path / "bad.txt"
    f.write_text(content)
    o = tmp_path / "out.yaml"
    res = run(runner, cli, [str(f), "-o", str(o)])
    assert res.exit_code == 1
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"ptzcal: error: {f}") and msg in lines[0], res.stderr
    assert "Traceback" not in res.stderr
    assert list(tmp_path.iterdir()) == [f]  # no output file, no temporary left behind


def test_bad_points_file_and_missing_file(runner, cli, tmp_path):
    f = tmp_path / "cam.txt"
    f.write_text(rows(P))
    pts = tmp_path / "pts.txt"
    pts.write_text("1 2 nan\n")
    res = run(runner, cli, [str(f), "--points", str(pts)])
    assert res.exit_code == 1 and f"ptzcal: error: {pts}: point 0" in res.stderr
    res = run(runner, cli, [str(tmp_path / "missing.P")])
    assert res.exit_code == 1 and "missing.P: file not found" in res.stderr


@pytest.mark.parametrize("args", [["--image-size", "640"], ["--image-size", "0x480"], ["--world-up", "up"],
                                  ["--method", "svd"]])
def test_usage_errors_exit_2(runner, cli, tmp_path, args):
    f = tmp_path / "cam.txt"
    f.write_text(rows(P))
    res = run(runner, cli, [str(f), *args])
    assert res.exit_code == 2 and not res.stdout
    assert f"Invalid value for '{args[0]}'" in res.stderr and repr(args[1]) in res.stderr


def test_warning_is_one_line(runner, cli, tmp_path):
    Ks = K.copy()
    Ks[0, 1] = 90.0  # strong skew: the Trucco steps warn and point to --method rq
    f = tmp_path / "cam.txt"
    f.write_text(rows(Ks @ np.hstack([R, T[:, None]])))
    res = run(runner, cli, [str(f)])
    assert res.exit_code == 0
    warn = [ln for ln in res.stderr.splitlines() if ln.startswith("ptzcal: warning:")]
    assert len(warn) == 1 and "method 'rq'" in warn[0]
    out = yaml.safe_load(res.stdout)
    assert out["intrinsics"]["skew"] == 0 and out["orthogonality_error"] > 0.1
    res = run(runner, cli, [str(f), "--method", "rq"])
    assert abs(yaml.safe_load(res.stdout)["intrinsics"]["skew"] - 90.0) < 1e-9 and "warning" not in res.stderr


def test_estimate_then_decompose_keeps_the_standard_errors(runner, cli, tmp_path):
    # issue 11 item 7: estimate writes camera_matrix_covariance; decompose propagates it (the parts both report
    # carry the same first-order errors), and JSON carries it as well as YAML
    est = runner.invoke(cli, ["estimate", "samples/rig.txt", "-o", str(tmp_path / "est.json"), "--format", "json"])
    assert est.exit_code == 0, est.stderr
    e = json.loads((tmp_path / "est.json").read_text())
    assert np.shape(e["camera_matrix_covariance"]) == (12, 12)
    res = run(runner, cli, [str(tmp_path / "est.json")])
    assert res.exit_code == 0 and not res.stderr, res.stderr
    out, ref = yaml.safe_load(res.stdout), e["standard_errors"]
    se, pose = out["standard_errors"], out["pose_standard_errors"]
    assert set(se) == {"fx", "fy", "ox", "oy", "skew"}  # the intrinsics' errors, as a camera file keeps them
    for k in ("fx", "fy", "ox", "oy"):
        assert se[k] == pytest.approx(ref[k], rel=1e-6), k
    for k in ("rot_x_deg", "rot_y_deg", "rot_z_deg"):
        assert pose[k] == pytest.approx(ref[k], rel=1e-6), k
    np.testing.assert_allclose(pose["translation"], [ref["tx"], ref["ty"], ref["tz"]], rtol=1e-6)
    assert all(pose[k] > 0 for k in ("pan_deg", "tilt_deg", "roll_deg")) and min(pose["camera_center"]) > 0


def test_estimate_decompose_center_pipeline_carries_the_errors(runner, cli, tmp_path):
    # README's pipeline: decompose's output "works as --intrinsics"; with estimate's covariance it once carried
    # list-valued standard_errors (camera_center) and every center/predict on it was refused
    est, cam = tmp_path / "est.yaml", tmp_path / "cam.yaml"
    assert runner.invoke(cli, ["estimate", "samples/rig.txt", "-o", str(est)]).exit_code == 0
    res = run(runner, cli, [str(est), "--image-size", "1280x960", "-o", str(cam)])
    assert res.exit_code == 0, res.stderr
    fx_se = yaml.safe_load(cam.read_text())["standard_errors"]["fx"]
    res = runner.invoke(cli, ["center", "1000", "100", "--intrinsics", str(cam), "--tilt", "-20"])
    assert res.exit_code == 0, res.stderr
    c = yaml.safe_load(res.stdout)
    assert 0 < c["pan_se_deg"] < 1 and 0 < c["tilt_se_deg"] < 1 and fx_se > 0
    res = runner.invoke(cli, ["predict", "640", "360", "--intrinsics", str(cam), "--from", "0", "0",
                              "--to", "10", "-5"])
    assert res.exit_code == 0, res.stderr
    assert yaml.safe_load(res.stdout)["u_to_se_px"] > 0


def test_standard_errors_without_a_covariance_are_not_dropped_silently(runner, cli, tmp_path):
    f = tmp_path / "est.yaml"
    f.write_text(yaml.safe_dump({"camera_matrix": P.tolist(), "standard_errors": {"fx": 3.0}}))
    res = run(runner, cli, [str(f)])
    assert res.exit_code == 0 and "standard_errors" not in yaml.safe_load(res.stdout)
    warn = [ln for ln in res.stderr.splitlines() if ln.startswith("ptzcal: warning:")]
    assert len(warn) == 1 and "standard_errors not propagated" in warn[0] and "camera_matrix_covariance" in warn[0]


@pytest.mark.parametrize("cov, msg", [
    (np.eye(11), r"key 'camera_matrix_covariance'.*shape"),
    (np.diag([-1.0] + [1.0] * 11), "not positive semi-definite"),
    (np.eye(12) + np.eye(12, k=1), "not symmetric"),
])
def test_bad_covariance_in_the_file_is_refused(runner, cli, tmp_path, cov, msg):
    f = tmp_path / "est.yaml"
    f.write_text(yaml.safe_dump({"camera_matrix": P.tolist(), "camera_matrix_covariance": cov.tolist()}))
    res = run(runner, cli, [str(f), "-o", str(tmp_path / "out.yaml")])
    assert res.exit_code == 1 and not (tmp_path / "out.yaml").exists()
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"ptzcal: error: {f}") and re.search(msg, lines[0]), res.stderr
