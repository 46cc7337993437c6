"""``ptzcal export``: formats, --zoom, cv2 reads the OpenCV output, errors name the file and key."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from ptzcal.io.camera_files import load_model

SAMPLE = str(Path(__file__).resolve().parents[2] / "samples" / "ptz_model.yaml")


def test_export_opencv_at_zoom_read_by_cv2(runner, cli, tmp_path):
    out = tmp_path / "cam.yml"
    r = runner.invoke(cli, ["export", SAMPLE, "--format", "opencv", "--zoom", "0.5", "-o", str(out)])
    assert r.exit_code == 0, r.output + r.stderr
    fs = cv2.FileStorage(str(out), cv2.FILE_STORAGE_READ)
    K = fs.getNode("camera_matrix").mat()
    fs.release()
    # zoom 0.5 is a table step of the sample: fx = fy = 2437.36, ox 640.5, oy 359.0
    np.testing.assert_allclose(K, [[2437.36, 0, 640.5], [0, 2437.36, 359.0], [0, 0, 1]], rtol=1e-12)
    assert load_model(out).intrinsics == load_model(SAMPLE).intrinsics_at(0.5)


def test_export_ros_and_json_and_ptzcal(runner, cli, tmp_path):
    r = runner.invoke(cli, ["export", SAMPLE, "--format", "ros", "--zoom", "1"])
    assert r.exit_code == 0
    ros = yaml.safe_load(r.stdout)
    assert ros["camera_name"] == "sample-ptz" and ros["camera_matrix"]["data"][0] == 4137.0
    r = runner.invoke(cli, ["export", SAMPLE, "--format", "json"])
    data = json.loads(r.stdout)
    assert data["ptzcal_model"] == 1 and len(data["ptz"]["zoom"]) == 5
    out = tmp_path / "copy.yaml"
    r = runner.invoke(cli, ["export", SAMPLE, "--format", "ptzcal", "-o", str(out)])
    assert r.exit_code == 0 and load_model(out).zoom_table == load_model(SAMPLE).zoom_table


def test_export_minimal_yaml_to_opencv(runner, cli, tmp_path):
    src = tmp_path / "min.yaml"
    src.write_text("image_width: 640\nimage_height: 480\nintrinsics: {fx: 500, fy: 501, ox: 319.5, oy: 239.5}\n")
    r = runner.invoke(cli, ["export", str(src), "--format", "opencv"])
    assert r.exit_code == 0 and r.stdout.startswith("%YAML:1.0\n---\n")
    assert "camera_matrix: !!opencv-matrix" in r.stdout and "distortion_coefficients: !!opencv-matrix" in r.stdout


def test_export_opencv_left_reference_to_ros(runner, cli, shared_data):
    r = runner.invoke(cli, ["export", str(shared_data("opencv-left", "left_intrinsics.yml")), "--format", "ros"])
    assert r.exit_code == 0
    ros = yaml.safe_load(r.stdout)
    assert ros["distortion_model"] == "plumb_bob"
    assert ros["camera_matrix"]["data"][0] == pytest.approx(535.9157, abs=1e-4)


def test_export_zoom_outside_table_fails_cleanly(runner, cli, tmp_path):
    out = tmp_path / "never.yml"
    r = runner.invoke(cli, ["export", SAMPLE, "--format", "opencv", "--zoom", "1.5", "-o", str(out)])
    assert r.exit_code == 1 and not out.exists()
    assert "ptzcal: error:" in r.stderr and "ptz_model.yaml" in r.stderr and "outside the zoom table" in r.stderr
    assert "Traceback" not in r.stderr
    r = runner.invoke(cli, ["export", SAMPLE, "--format", "opencv", "--zoom", "1.5", "--extrapolate"])
    assert r.exit_code == 0


def test_export_broken_file_names_file_and_key(runner, cli, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("ptzcal_model: 1\nimage_width: 640\nimage_height: 480\n"
                   "intrinsics: {fx: 800, fy: 800, ox: 320, oy: 240}\n"
                   "ptz:\n  zoom:\n  - {zoom: 0, fx: 800, fy: 800, ox: 320, oy: 240}\n"
                   "  - {zoom: 1, fx: [1, 2], fy: 800, ox: 320, oy: 240}\n")
    r = runner.invoke(cli, ["export", str(bad), "--format", "ros"])
    assert r.exit_code == 1
    assert str(bad) in r.stderr and "ptz.zoom[1].fx" in r.stderr and "must be a number" in r.stderr


@pytest.mark.parametrize("fmt", ["opencv", "ros"])
def test_single_camera_formats_warn_that_the_zoom_table_is_dropped(runner, cli, tmp_path, fmt):
    out = tmp_path / "cam.yaml"
    r = runner.invoke(cli, ["export", SAMPLE, "--format", fmt, "-o", str(out)])
    assert r.exit_code == 0, r.stderr
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("ptzcal: warning:")
    assert "zoom table (5 steps, zoom 0..1)" in r.stderr
    assert load_model(out).intrinsics.fx == load_model(SAMPLE).intrinsics.fx  # the reference camera is written
    r = runner.invoke(cli, ["export", SAMPLE, "--format", fmt, "--zoom", "0.25", "-o", str(out)])
    assert r.exit_code == 0 and r.stderr == ""
