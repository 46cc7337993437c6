"""Reading camera matrices: YAML/JSON, 3 rows of 4 numbers, ROS/OpenCV matrix forms, points, and bad files."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

from ptzcal.errors import InputError
from ptzcal.io.matrices import parse_camera_matrix, read_camera_matrix, read_world_points

P = np.arange(12, dtype=float).reshape(3, 4) + 1.0
P_ROWS = "\n".join(" ".join(f"{v:.17g}" for v in row) for row in P) + "\n"


def test_text_file_of_three_rows(tmp_path):
    f = tmp_path / "cam.P"
    f.write_text("# a VGG-style P file\nm1 m2 m3 m4\n" + P_ROWS.replace(" ", ", ", 2))
    cam = read_camera_matrix(f)
    assert np.array_equal(cam.matrix, P) and cam.points is None and cam.source == str(f)


def test_merton_vgg_file(shared_data):
    cam = read_camera_matrix(shared_data("merton1", "2D", "001.P"))
    assert cam.matrix.shape == (3, 4) and abs(cam.matrix[0, 3] - 1.0826906692106693e04) < 1e-9


def test_yaml_with_points_centroid():
    text = f"camera_matrix: {P.tolist()}\nmethod: dlt\npoints_centroid: [1.0, 2.0, 3.0]\n"
    cam = parse_camera_matrix(text, "est.yaml")
    assert np.array_equal(cam.matrix, P)
    assert cam.points.tolist() == [[1.0, 2.0, 3.0]] and cam.points_from == "points_centroid"


def test_json_with_world_points():
    text = json.dumps({"camera_matrix": P.tolist(), "world": [[0, 0, 1], [1, 1, 2]]})
    cam = parse_camera_matrix(text, "est.json")
    assert cam.points.shape == (2, 3) and cam.points_from == "world"


def test_ros_projection_matrix_and_opencv_matrix():
    ros = ("image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 3, cols: 3, data: [1, 0, 0, 0, 1, 0, 0, 0, 1]}\n"
           "projection_matrix: {rows: 3, cols: 4, data: " + str(P.ravel().tolist()) + "}\n")
    # a ROS file's camera_matrix is K (3x3): the 3x4 projection_matrix is used
    assert np.array_equal(parse_camera_matrix(ros, "ros.yaml").matrix, P)
    with pytest.raises(InputError, match=r"k.yaml: key 'camera_matrix': .*got \(3, 3\)"):
        parse_camera_matrix(ros.split("projection_matrix")[0], "k.yaml")
    only_p = "projection_matrix: {rows: 3, cols: 4, data: " + str(P.ravel().tolist()) + "}\n"
    assert np.array_equal(parse_camera_matrix(only_p, "p.yaml").matrix, P)
    ocv = ("%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 4\n   dt: d\n   data: "
           + str(P.ravel().tolist()) + "\n")
    assert np.array_equal(parse_camera_matrix(ocv, "ocv.yml").matrix, P)


def test_stdin(monkeypatch):
    monkeypatch.setattr("sys.stdin", io.StringIO(P_ROWS))
    cam = read_camera_matrix("-")
    assert np.array_equal(cam.matrix, P) and cam.source == "<stdin>"


@pytest.mark.parametrize("text, msg", [
    ("1 2 3 4\n5 6 7 8\n", r"m.txt: expected 3 rows of 4 numbers .*got 2 rows"),
    ("1 2 3\n4 5 6\n7 8 9\n", r"m.txt:1: expected 4 columns, got 3"),
    ("1 2 3 4\n5 6 7 8\n9 10 11 x\n", r"m.txt:3: not a number: 'x'"),
    ("1 2 3 4\n5 6 7 8\n9 10 11 nan\n", r"m.txt: .*non-finite"),
    ("", r"m.txt: no numeric rows"),
    ("camera_matrix: [[1, 2, 3], [4, 5, 6], [7, 8, 9]]\n", r"m.txt: key 'camera_matrix': must have shape \(3, 4\)"),
    ("camera_matrix: [[1, 2, 3, .nan], [4, 5, 6, 1], [7, 8, 9, 1]]\n", r"key 'camera_matrix': holds a non-finite"),
    ("camera_matrix: [[1, 2, a, 4], [4, 5, 6, 1], [7, 8, 9, 1]]\n", r"key 'camera_matrix': must hold numbers"),
    ("method: dlt\n", r"m.txt: key 'camera_matrix': missing key"),
    ("camera_matrix: [[1, 2\n", r"m.txt.*cannot parse YAML"),
    ("camera_matrix: {rows: 3, cols: 4, data: [1, 2]}\n", r"key 'camera_matrix': matrix has 2 values"),
    (f"camera_matrix: {P.tolist()}\npoints_centroid: [1, 2]\n", r"key 'points_centroid': must have shape \(3\)"),
])
def test_bad_files_name_the_file(text, msg):
    with pytest.raises(InputError, match=msg):
        parse_camera_matrix(text, "m.txt")


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="nope.yaml: file not found"):
        read_camera_matrix(tmp_path / "nope.yaml")


def test_world_points_three_or_five_columns(tmp_path):
    f = tmp_path / "pts.txt"
    f.write_text("X Y Z u v\n1 2 3 10 20\n4 5 6 30 40\n")
    assert read_world_points(f).tolist() == [[1, 2, 3], [4, 5, 6]]
    f.write_text("1 2 3\n")
    assert read_world_points(f).shape == (1, 3)
    f.write_text("1 2 3\n4 inf 6\n")
    with pytest.raises(InputError, match="pts.txt: point 1 .*non-finite"):
        read_world_points(f)
    f.write_text("1 2 3 4\n")
    with pytest.raises(InputError, match="pts.txt:1: expected 3 or 5 columns"):
        read_world_points(f)
