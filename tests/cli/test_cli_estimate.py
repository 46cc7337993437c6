"""CLI: ``ptzcal estimate`` and ``ptzcal synth rig`` (CliRunner: exit codes, stderr, re-read outputs)."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import yaml


@pytest.fixture
def rig_files(runner, cli, tmp_path):
    pts, truth = tmp_path / "rig.txt", tmp_path / "truth.yaml"
    res = runner.invoke(cli, ["synth", "rig", "--seed", "4", "--points", "60", "--noise", "0.3",
                              "-o", str(pts), "--truth", str(truth)])
    assert res.exit_code == 0, res.output
    return pts, yaml.safe_load(truth.read_text())


def test_estimate_to_file_matches_truth(runner, cli, rig_files, tmp_path):
    pts, truth = rig_files
    out = tmp_path / "est.yaml"
    res = runner.invoke(cli, ["estimate", str(pts), "-o", str(out)])
    assert res.exit_code == 0, res.stderr
    assert res.stdout == ""
    data = yaml.safe_load(out.read_text())
    for key in ("camera_matrix", "method", "refined", "points", "inliers", "rms_px", "max_px",
                "standard_errors", "points_centroid", "intrinsics"):
        assert key in data
    assert data["method"] == "dlt" and data["refined"] is True and data["points"] == data["inliers"] == 60
    P, Pt = np.array(data["camera_matrix"]), np.array(truth["camera_matrix"])
    assert np.linalg.norm(P[2, :3]) == pytest.approx(1.0)
    assert np.abs(P / np.linalg.norm(P) - Pt / np.linalg.norm(Pt)).max() < 2e-3  # same camera, same sign
    se = data["standard_errors"]
    for k in ("fx", "fy", "ox", "oy"):
        assert abs(data["intrinsics"][k] - truth["intrinsics"][k]) < 4 * se[k]
    assert 0.2 < data["rms_px"] < 0.45  # noise 0.3 px per axis -> RMS of 2D error ~ 0.3 * sqrt(2) * sqrt(50/60)
    # the centroid is in front of the camera (positive depth)
    assert P[2] @ np.append(data["points_centroid"], 1.0) > 0


def test_stdin_json_and_no_refine(runner, cli, rig_files):
    pts, _ = rig_files
    res = runner.invoke(cli, ["estimate", "-", "--no-refine", "--method", "pinv", "--format", "json"],
                        input=pts.read_text())
    assert res.exit_code == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["refined"] is False and data["method"] == "pinv" and "standard_errors" not in data
    assert np.array(data["camera_matrix"]).shape == (3, 4)


def test_world_and_image_files_and_with_points(runner, cli, rig_files, tmp_path):
    pts, truth = rig_files
    rows = np.loadtxt(pts, skiprows=1)
    w, i = tmp_path / "w.txt", tmp_path / "i.txt"
    np.savetxt(w, rows[:, :3])
    np.savetxt(i, rows[:, 3:])
    res = runner.invoke(cli, ["estimate", "--world", str(w), "--image", str(i), "--with-points"])
    assert res.exit_code == 0, res.stderr
    data = yaml.safe_load(res.stdout)
    np.testing.assert_allclose(data["world"], rows[:, :3])
    np.testing.assert_allclose(data["image"], rows[:, 3:])
    # the embedded points make the output a valid input again
    again = runner.invoke(cli, ["estimate", "-"], input=res.stdout)
    assert again.exit_code == 0, again.stderr
    np.testing.assert_allclose(yaml.safe_load(again.stdout)["camera_matrix"], data["camera_matrix"], rtol=1e-9)


def test_ransac_reports_inlier_indices(runner, cli, tmp_path):
    pts, truth = tmp_path / "o.txt", tmp_path / "t.yaml"
    res = runner.invoke(cli, ["synth", "rig", "--seed", "2", "--points", "80", "--outliers", "0.25",
                              "-o", str(pts), "--truth", str(truth)])
    assert res.exit_code == 0
    outliers = set(yaml.safe_load(truth.read_text())["outlier_indices"])
    assert len(outliers) == 20
    res = runner.invoke(cli, ["estimate", str(pts), "--ransac", "3", "--seed", "1"])
    assert res.exit_code == 0, res.stderr
    data = yaml.safe_load(res.stdout)
    assert set(data["inlier_indices"]) == set(range(80)) - outliers
    assert data["inliers"] == 60 and data["ransac_px"] == 3.0 and data["rms_px"] < 1.0


def test_pinv_warning_is_one_line(runner, cli, tmp_path):
    pts = tmp_path / "a34.txt"
    assert runner.invoke(cli, ["synth", "rig", "--a34-zero", "-o", str(pts)]).exit_code == 0
    res = runner.invoke(cli, ["estimate", str(pts), "--method", "pinv", "--no-refine"])
    assert res.exit_code == 0
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ptzcal: warning: pinv fixes a34 = 1")
    ok = runner.invoke(cli, ["estimate", str(pts)])
    assert ok.exit_code == 0 and ok.stderr == ""


@pytest.mark.parametrize("content, match", [
    ("X Y Z u v\n" + "\n".join(f"{i % 3} {i // 3} 0 {i} {2 * i}" for i in range(10)) + "\n", "coplanar"),
    ("0 0 1 10 20\n1 0 1 30 40\n", r"N >= 6, got \(2, 2\)"),
    ("0 0 1 10 20 5\n", "expected 5 columns, got 6"),
    ("0 0 1 10 20\n0 0 1 10 abc\n", "not a number"),
    ("world: [[0, 0, 1]]\n", "key 'image': missing key"),
    ("0 0 1 10 20\n" * 8, "duplicates row 0"),
    ("0 0 1 nan 20\n1 0 2 3 4\n0 1 3 5 6\n1 1 4 7 8\n2 0 1 1 1\n0 2 2 3 3\n", "non-finite"),
])
def test_bad_input_one_line_names_file_no_output(runner, cli, tmp_path, content, match):
    bad, out = tmp_path / "bad.txt", tmp_path / "out.yaml"
    bad.write_text(content)
    res = runner.invoke(cli, ["estimate", str(bad), "-o", str(out)])
    assert res.exit_code == 1
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"ptzcal: error: {bad}") and "Traceback" not in res.stderr
    assert re.search(match, lines[0])
    assert not out.exists() and [p.name for p in tmp_path.iterdir()] == ["bad.txt"]


def test_missing_file_and_usage_errors(runner, cli, tmp_path):
    res = runner.invoke(cli, ["estimate", str(tmp_path / "nope.txt")])
    assert res.exit_code == 1 and "nope.txt: file not found" in res.stderr
    res = runner.invoke(cli, ["estimate"])
    assert res.exit_code == 2 and "no input" in res.stderr
    res = runner.invoke(cli, ["estimate", "x.txt", "--world", "w.txt"])
    assert res.exit_code == 2 and "not both" in res.stderr
    res = runner.invoke(cli, ["estimate", "--world", "w.txt"])
    assert res.exit_code == 2 and "both --world and --image" in res.stderr
    assert runner.invoke(cli, ["estimate", "x.txt", "--method", "svd"]).exit_code == 2
    assert runner.invoke(cli, ["estimate", "x.txt", "--ransac", "-1"]).exit_code == 2


def test_mismatched_world_image_files(runner, cli, tmp_path):
    w, i = tmp_path / "w.txt", tmp_path / "i.txt"
    w.write_text("0 0 1\n" * 7)
    i.write_text("1 2\n" * 6)
    res = runner.invoke(cli, ["estimate", "--world", str(w), "--image", str(i)])
    assert res.exit_code == 1 and "w.txt has 7 world points" in res.stderr and "i.txt has 6" in res.stderr


def test_synth_rig_reproducible_and_validated(runner, cli):
    a = runner.invoke(cli, ["synth", "rig", "--seed", "9", "--points", "12"])
    b = runner.invoke(cli, ["synth", "rig", "--seed", "9", "--points", "12"])
    c = runner.invoke(cli, ["synth", "rig", "--seed", "10", "--points", "12"])
    assert a.exit_code == b.exit_code == 0 and a.stdout == b.stdout != c.stdout
    assert a.stdout.splitlines()[0] == "X Y Z u v" and len(a.stdout.splitlines()) == 13
    assert runner.invoke(cli, ["synth", "rig", "--size", "big"]).exit_code == 2
    assert runner.invoke(cli, ["synth", "rig", "--points", "3"]).exit_code == 2
    assert runner.invoke(cli, ["synth", "rig", "--outliers", "1"]).exit_code == 2


def test_sample_files_are_synth_output(runner, cli):
    """samples/rig.txt is reproduced by the command documented in docs/estimate.md."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "samples"
    res = runner.invoke(cli, ["synth", "rig", "--seed", "2024", "--points", "60"])
    assert res.stdout == (root / "rig.txt").read_text()


def test_estimate_pipes_into_decompose(runner, cli, rig_files):
    pytest.importorskip("ptzcal.cli.decompose")
    pts, truth = rig_files
    est = runner.invoke(cli, ["estimate", str(pts)])
    dec = runner.invoke(cli, ["decompose", "-"], input=est.stdout)
    assert dec.exit_code == 0, dec.stderr
    d = yaml.safe_load(dec.stdout)
    assert d["sign_rule"] == "points"
    np.testing.assert_allclose(d["camera_center"], truth["camera_center"], atol=0.05)


def test_estimate_names_the_worst_points_and_writes_residuals_on_request(runner, cli, rig_files, tmp_path):
    pts, _ = rig_files
    rows = pts.read_text().splitlines()
    cells = rows[1 + 13].split()  # point 13 (0-based; the file has a header line) clicked 10 px off
    cells[3] = str(float(cells[3]) + 10.0)
    rows[1 + 13] = " ".join(cells)
    bad = tmp_path / "clicked.txt"
    bad.write_text("\n".join(rows) + "\n")
    res = runner.invoke(cli, ["estimate", str(bad), "--residuals"])
    assert res.exit_code == 0, res.stderr
    assert re.search(r"ptzcal: warning: point 13 \(0-based row\) is [\d.]+ px off", res.stderr), res.stderr
    data = yaml.safe_load(res.stdout)
    assert data["worst_points"][0]["index"] == 13 and len(data["residuals_px"]) == 60
    assert data["residuals_px"][13] == pytest.approx(data["worst_points"][0]["residual_px"])
    assert data["residuals_px"][13] == pytest.approx(data["max_px"])
    plain = yaml.safe_load(runner.invoke(cli, ["estimate", str(pts)]).stdout)
    assert "residuals_px" not in plain and len(plain["worst_points"]) == 5


def test_estimate_warns_when_zero_skew_does_not_fit(runner, cli, tmp_path):
    from ptzcal.synth.rig import make_rig

    rig = make_rig(21, n_points=20, noise_px=0.75, skew=7.7)
    pts = tmp_path / "skewed.txt"
    np.savetxt(pts, np.hstack([rig.world, rig.image]))
    res = runner.invoke(cli, ["estimate", str(pts)])
    assert res.exit_code == 0 and "zero skew does not fit" in res.stderr and "--free-skew" in res.stderr
    data = yaml.safe_load(res.stdout)
    assert data["zero_skew_test"]["fits"] is False and any("--free-skew" in w for w in data["warnings"])
    res = runner.invoke(cli, ["estimate", str(pts), "--free-skew"])
    assert res.exit_code == 0 and res.stderr == "" and "zero_skew_test" not in yaml.safe_load(res.stdout)
