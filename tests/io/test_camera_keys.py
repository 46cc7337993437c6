"""Camera files written by other tools, each in that tool's own convention (issue 11 item 1, issue 12): every key
that looks like a camera parameter is used or the file is refused naming it; contradictory spellings are refused
naming both."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import yaml

from ptzcal.errors import InputError
from ptzcal.io.camera_files import CAMERA_KEYS, NOT_CAMERA_KEYS, load_intrinsics, load_model
from tests.camera_texts import ros_camera_info

K = np.array([[812.5, 0.0, 321.25], [0.0, 809.75, 238.5], [0.0, 0.0, 1.0]])
DIST5 = np.array([-0.265, 0.08, 0.001, -0.0005, 0.01])


def _cv_write(path, **nodes) -> str:
    """A file written by cv2.FileStorage itself (OpenCV's own writer)."""
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    for key, value in nodes.items():
        fs.write(key, value)
    fs.release()
    return str(path)


def _check(intr, dist=DIST5, size=(640, 480)):
    np.testing.assert_allclose(intr.K, K, rtol=0, atol=1e-12)
    np.testing.assert_allclose(intr.distortion, dist, rtol=0, atol=1e-15)
    assert (intr.image_width, intr.image_height) == size


@pytest.mark.parametrize("kkey, dkey", [("camera_matrix", "distortion_coefficients"), ("camera_matrix", "dist_coeffs"),
                                        ("camera_matrix", "dist_coeff"), ("cameraMatrix", "distCoeffs"),
                                        ("K", "D"), ("M1", "D1")])
def test_opencv_spellings_written_by_filestorage(tmp_path, kkey, dkey):
    p = _cv_write(tmp_path / "cv.yaml", image_width=640, image_height=480, **{kkey: K, dkey: DIST5.reshape(-1, 1)})
    intr = load_intrinsics(p)
    _check(intr)
    assert intr.distortion_model == "plumb_bob"


def test_dist_coeffs_changes_the_answer_of_center(tmp_path, runner):
    # the case: the same camera with dist_coeffs and with distortion_coefficients gives one answer
    from ptzcal.cli.main import cli

    a = _cv_write(tmp_path / "a.yaml", image_width=640, image_height=480, camera_matrix=K, dist_coeffs=DIST5)
    b = _cv_write(tmp_path / "b.yaml", image_width=640, image_height=480, camera_matrix=K,
                  distortion_coefficients=DIST5)
    none = _cv_write(tmp_path / "c.yaml", image_width=640, image_height=480, camera_matrix=K)
    out = []
    for p in (a, b, none):
        res = runner.invoke(cli, ["center", "20", "20", "--intrinsics", p])
        assert res.exit_code == 0, res.output
        out.append(yaml.safe_load(res.stdout)["delta_pan_deg"])
    assert out[0] == out[1] and abs(out[0] - out[2]) > 0.5


def test_opencv_calibration_sample_file(tmp_path):
    # the keys OpenCV's calibration sample (samples/cpp/calibration.cpp) writes, multi-channel matrices included
    p = _cv_write(tmp_path / "out_camera_data.yml", calibration_time="Wed 16 Dec 2026", nr_of_frames=3,
                  image_width=640, image_height=480, board_width=9, board_height=6, square_size=0.025, flags=0,
                  fisheye_model=0, camera_matrix=K, distortion_coefficients=DIST5.reshape(-1, 1),
                  avg_reprojection_error=0.393, per_view_reprojection_errors=np.array([[0.3], [0.4], [0.45]]),
                  extrinsic_parameters=np.zeros((3, 6)),
                  image_points=np.zeros((3, 54, 1, 2), np.float32).reshape(3, 54, 2),
                  grid_points=np.zeros((1, 54, 3), np.float32).reshape(54, 3))
    m = load_model(p)
    _check(m.intrinsics)
    assert m.reprojection_rms_px == pytest.approx(0.393)


ROS1_MESSAGE = """header:
  seq: 12
  stamp: {secs: 1700000000, nsecs: 5}
  frame_id: camera
height: 480
width: 640
distortion_model: plumb_bob
D: [-0.265, 0.08, 0.001, -0.0005, 0.01]
K: [812.5, 0.0, 321.25, 0.0, 809.75, 238.5, 0.0, 0.0, 1.0]
R: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
P: [812.5, 0.0, 321.25, 0.0, 0.0, 809.75, 238.5, 0.0, 0.0, 0.0, 1.0, 0.0]
binning_x: 0
binning_y: 0
roi: {x_offset: 0, y_offset: 0, height: 0, width: 0, do_rectify: false}
"""

ROS2_MESSAGE = """header:
  stamp:
    sec: 1700000000
    nanosec: 5
  frame_id: camera
height: 480
width: 640
distortion_model: plumb_bob
d:
- -0.265
- 0.08
- 0.001
- -0.0005
- 0.01
k:
- 812.5
- 0.0
- 321.25
- 0.0
- 809.75
- 238.5
- 0.0
- 0.0
- 1.0
r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
p: [812.5, 0.0, 321.25, 0.0, 0.0, 809.75, 238.5, 0.0, 0.0, 0.0, 1.0, 0.0]
binning_x: 0
binning_y: 0
roi:
  x_offset: 0
  y_offset: 0
  height: 0
  width: 0
  do_rectify: false
"""

ROS_PARSERS = ros_camera_info(640, 480, "dome_1", "812.5, 0, 321.25, 0, 809.75, 238.5, 0, 0, 1",
                              "-0.265, 0.08, 0.001, -0.0005, 0.01",
                              "812.5, 0, 321.25, 0, 0, 809.75, 238.5, 0, 0, 0, 1, 0")

KALIBR = """cam0:
  cam_overlaps: []
  camera_model: pinhole
  distortion_coeffs: [-0.265, 0.08, 0.001, -0.0005]
  distortion_model: radtan
  intrinsics: [812.5, 809.75, 321.25, 238.5]
  resolution: [640, 480]
  rostopic: /cam0/image_raw
  T_cam_imu:
  - [1.0, 0.0, 0.0, 0.0]
  - [0.0, 1.0, 0.0, 0.0]
  - [0.0, 0.0, 1.0, 0.0]
  - [0.0, 0.0, 0.0, 1.0]
"""


@pytest.mark.parametrize("text", [ROS1_MESSAGE, ROS2_MESSAGE, ROS_PARSERS], ids=["ros1-echo", "ros2-echo",
                                                                                  "camera_calibration_parsers"])
def test_ros_camera_info(tmp_path, text):
    p = tmp_path / "camera_info.yaml"
    p.write_text(text)
    m = load_model(p)
    _check(m.intrinsics)
    assert m.intrinsics.distortion_model == "plumb_bob"


def test_kalibr_camchain(tmp_path):
    p = tmp_path / "camchain.yaml"
    p.write_text(KALIBR)
    intr = load_intrinsics(p)
    _check(intr, dist=DIST5[:4])
    assert intr.distortion_model == "plumb_bob"  # radtan = k1 k2 p1 p2


def _refused(tmp_path, text, key, reason):
    p = tmp_path / "f.yaml"
    p.write_text(text)
    with pytest.raises(InputError, match=reason) as exc:
        load_model(p)
    assert exc.value.key == key and exc.value.source == str(p), str(exc.value)
    return exc.value


def test_unknown_camera_key_is_refused_naming_it(tmp_path):
    _refused(tmp_path, ROS_PARSERS + "focal_length: 1200\n", "focal_length", "looks like a camera parameter")
    _refused(tmp_path, ROS1_MESSAGE + "dist: [0.1, 0, 0, 0, 0]\n", "dist", "looks like a camera parameter")


@pytest.mark.parametrize("extra, key", [
    ("dist_coeffs: [0.1, 0, 0, 0, 0]\n", "dist_coeffs"),  # next to distortion_coefficients
    ("K: [800, 0, 320, 0, 800, 240, 0, 0, 1]\n", "K"),  # next to camera_matrix
    ("width: 1280\nheight: 720\n", "width"),  # next to image_width
    ("image_size: [1280, 720]\n", "image_size"),
])
def test_two_spellings_that_differ_are_refused_naming_both(tmp_path, extra, key):
    err = _refused(tmp_path, ROS_PARSERS + extra, key, "both given and differ")
    assert key in err.reason


def test_two_spellings_that_agree_are_read(tmp_path):
    p = tmp_path / "f.yaml"
    p.write_text(ROS_PARSERS + "image_size: [640, 480]\nD: [-0.265, 0.08, 0.001, -0.0005, 0.01]\n")
    _check(load_intrinsics(p))


@pytest.mark.parametrize("text, key, reason", [
    (ROS1_MESSAGE.replace("binning_x: 0", "binning_x: 2"), "binning_x", "binned"),
    (ROS1_MESSAGE.replace("x_offset: 0, y_offset: 0, height: 0, width: 0",
                          "x_offset: 10, y_offset: 0, height: 100, width: 100"), "roi", "region of interest"),
    (ROS_PARSERS.replace("plumb_bob", "equidistant").replace("cols: 5", "cols: 4").replace(", 0.01]", "]"),
     "distortion_model", "fisheye"),
    (KALIBR.replace("radtan", "equidistant"), "cam0.distortion_model", "fisheye"),
    (KALIBR.replace("pinhole", "omni"), "cam0.camera_model", "pinhole cameras only"),
    (KALIBR + KALIBR.replace("cam0", "cam1"), "cam1", "camchain of 2 cameras"),
    (ROS_PARSERS + "M2: [800, 0, 320, 0, 800, 240, 0, 0, 1]\n", "M2", "second camera"),
    (ROS_PARSERS + "fisheye_model: 1\n", "fisheye_model", "fisheye"),
])
def test_cameras_ptzcal_cannot_read_are_refused(tmp_path, text, key, reason):
    _refused(tmp_path, text, key, reason)


PTZCAL = "image_width: 640\nimage_height: 480\nintrinsics: {fx: 812.5, fy: 809.75, ox: 321.25, oy: 238.5}\n"


@pytest.mark.parametrize("extra, key", [
    ("camera_matrix: {rows: 3, cols: 3, data: [1600, 0, 320, 0, 1600, 240, 0, 0, 1]}\n", "camera_matrix"),
    ("K: [[1600, 0, 320], [0, 1600, 240], [0, 0, 1]]\n", "K"),
    ("dist_coeffs: [0.1, 0, 0, 0, 0]\n", "dist_coeffs"),
    ("image_size: [1280, 720]\n", "image_size"),
])
def test_ptzcal_file_contradicted_by_a_ros_or_opencv_key(tmp_path, extra, key):
    err = _refused(tmp_path, PTZCAL + extra, key, "both given and differ")
    assert key in err.reason


def test_ptzcal_file_with_agreeing_K_and_a_projection_matrix_is_read(tmp_path):
    # samples/rig_truth.yaml and decompose output: K that agrees, camera_matrix 3x4 (the projection matrix)
    p = tmp_path / "f.yaml"
    p.write_text(PTZCAL + "K: [[812.5, 0, 321.25], [0, 809.75, 238.5], [0, 0, 1]]\n"
                 "camera_matrix: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]\n")
    assert load_intrinsics(p).fx == 812.5


def test_the_key_table_is_in_the_docs():
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "model-file.md").read_text()
    for key in [k for keys in CAMERA_KEYS.values() for k in keys] + list(NOT_CAMERA_KEYS)[:5]:
        assert f"`{key}`" in doc, key


@pytest.mark.parametrize("key", ["fx", "cx", "k1", "skew"])
def test_ptzcal_file_with_a_camera_value_at_the_top_level_is_refused(tmp_path, key):
    _refused(tmp_path, PTZCAL + f"{key}: 0.5\n", key, "not read at the top level")
