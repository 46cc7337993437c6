"""Camera files: ptzcal model schema, OpenCV FileStorage and ROS camera_info, round trips, broken files."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import yaml

from ptzcal.errors import InputError
from ptzcal.geometry.camera import Intrinsics
from ptzcal.io.camera_files import (
    dumps_opencv,
    dumps_ptzcal,
    dumps_ros,
    load_intrinsics,
    load_model,
    mapping_from_model,
)
from ptzcal.model import PTZModel, UnitMapping, ZoomStep

ROOT_SAMPLE = "samples/ptz_model.yaml"


@pytest.fixture
def camera():
    return Intrinsics(fx=812.25, fy=809.5, ox=321.75, oy=238.125, skew=0.5, image_width=640, image_height=480,
                      distortion_model="plumb_bob", distortion=(-0.21, 0.13, 0.001, -0.0005, 0.02))


@pytest.fixture
def model(camera):
    steps = (ZoomStep(0.0, 812.25, 809.5, 321.75, 238.125, skew=0.5, distortion_model="plumb_bob",
                      distortion=(-0.21, 0.13, 0.001, -0.0005, 0.02), extra={"reprojection_rms_px": 0.3}),
             ZoomStep(2.0, 2400.0, 2398.0, 322.0, 239.0),
             ZoomStep(5.0, 6000.0, 5995.0, 323.0, 240.0))
    return PTZModel(camera_name="dome-1", intrinsics=camera,
                    pan_units=UnitMapping(170.0, 2.0, -1, (-1.0, 1.0), {"scale_deg_per_unit": 0.1}, 0.05),
                    tilt_units=UnitMapping(90.0, -45.0, 1, (0.0, 1.0)), zoom_table=steps,
                    standard_errors={"fx": 0.9, "fy": 0.8}, reprojection_rms_px=0.31,
                    provenance={"command": "test", "inputs": [], "created": "2024-01-01T00:00:00Z"})


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_ptzcal_round_trip_is_exact(tmp_path, model):
    p = _write(tmp_path, "m.yaml", dumps_ptzcal(model))
    back = load_model(p)
    assert mapping_from_model(back) == mapping_from_model(model)
    assert back.pan_units == model.pan_units and back.zoom_table == model.zoom_table
    assert load_intrinsics(p, zoom=2.0).fx == 2400.0
    # JSON is the same mapping
    pj = _write(tmp_path, "m.json", dumps_ptzcal(model, fmt="json"))
    assert mapping_from_model(load_model(pj)) == mapping_from_model(model)


def test_opencv_export_is_read_by_cv2_filestorage(tmp_path, camera):
    p = _write(tmp_path, "cam.yml", dumps_opencv(camera))
    assert p.read_text().startswith("%YAML:1.0\n---\n")
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
    try:
        np.testing.assert_array_equal(fs.getNode("camera_matrix").mat(), camera.K)
        np.testing.assert_array_equal(fs.getNode("distortion_coefficients").mat().ravel(), camera.distortion)
        assert fs.getNode("image_width").real() == 640 and fs.getNode("image_height").real() == 480
    finally:
        fs.release()


def test_ptzcal_opencv_ptzcal_loses_nothing_it_can_hold(tmp_path, model):
    back = load_model(_write(tmp_path, "cam.yml", dumps_opencv(model)))
    assert back.intrinsics == model.intrinsics  # K with skew, distortion, image size, bit for bit
    assert back.camera_name == "dome-1" and back.reprojection_rms_px == model.reprojection_rms_px
    at2 = load_model(_write(tmp_path, "z2.yml", dumps_opencv(model, zoom=2.0)))
    assert at2.intrinsics == model.intrinsics_at(2.0)


def test_ptzcal_ros_ptzcal_loses_nothing_it_can_hold(tmp_path, model):
    text = dumps_ros(model, zoom=5.0)
    data = yaml.safe_load(text)
    assert set(data) == {"image_width", "image_height", "camera_name", "camera_matrix", "distortion_model",
                         "distortion_coefficients", "rectification_matrix", "projection_matrix"}
    for key, (r, c) in {"camera_matrix": (3, 3), "rectification_matrix": (3, 3), "projection_matrix": (3, 4),
                        "distortion_coefficients": (1, 5)}.items():
        assert (data[key]["rows"], data[key]["cols"]) == (r, c) and len(data[key]["data"]) == r * c
    P = np.array(data["projection_matrix"]["data"]).reshape(3, 4)
    at5 = model.intrinsics_at(5.0)
    np.testing.assert_array_equal(P, np.hstack([at5.K, np.zeros((3, 1))]))
    np.testing.assert_array_equal(np.array(data["rectification_matrix"]["data"]), np.eye(3).ravel())
    back = load_model(_write(tmp_path, "ros.yaml", text))
    assert back.intrinsics == at5 and back.camera_name == "dome-1"
    # the reference camera too (skew and all five coefficients)
    assert load_model(_write(tmp_path, "ros0.yaml", dumps_ros(model))).intrinsics == model.intrinsics


def test_reads_files_written_by_cv2_filestorage(tmp_path, camera):
    p = str(tmp_path / "cv.yml")
    fs = cv2.FileStorage(p, cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 640)
    fs.write("image_height", 480)
    fs.write("camera_matrix", camera.K)
    fs.write("distortion_coefficients", np.array(camera.distortion).reshape(1, 5))
    fs.write("avg_reprojection_error", 0.25)
    fs.release()
    m = load_model(p)
    np.testing.assert_allclose(m.intrinsics.K, camera.K, rtol=1e-15)
    np.testing.assert_allclose(m.intrinsics.distortion, camera.distortion, rtol=1e-15)
    assert m.image_width == 640 and m.reprojection_rms_px == 0.25


def test_reads_opencv_sample_names_m1_d1(tmp_path):
    text = ("%YAML:1.0\n---\nM1: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
            "   data: [ 5.3e+02, 0., 3.2e+02, 0., 5.31e+02, 2.4e+02, 0., 0., 1. ]\n"
            "D1: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ -0.1, 0.01, 0., 0., 0. ]\n")
    i = load_intrinsics(_write(tmp_path, "intrinsics.yml", text))
    assert (i.fx, i.fy, i.ox, i.oy) == (530.0, 531.0, 320.0, 240.0)
    assert i.distortion_model == "plumb_bob" and i.distortion[0] == -0.1


def test_reads_opencv_left_reference_file(shared_data):
    m = load_model(shared_data("opencv-left", "left_intrinsics.yml"))
    i = m.intrinsics
    assert i.fx == pytest.approx(535.9157, abs=1e-4) and i.fy == i.fx
    assert (i.ox, i.oy) == pytest.approx((342.2832, 235.5708), abs=1e-4)
    assert i.distortion == pytest.approx((-0.26637, -0.03859, 0.00178, -0.00028, 0.23839), abs=1e-5)
    assert i.image_size == (640, 480) and m.reprojection_rms_px == pytest.approx(0.3926, abs=1e-4)


def test_minimal_yaml_and_decompose_output(tmp_path):
    p = _write(tmp_path, "min.yaml", "image_width: 640\nimage_height: 480\nintrinsics: {fx: 500, fy: 500, ox: 320, "
                                      "oy: 240}\n")
    i = load_intrinsics(p)
    assert (i.fx, i.skew, i.image_size, i.distortion_model) == (500.0, 0.0, (640, 480), "none")
    dec = _write(tmp_path, "dec.yaml", "intrinsics: {fx: 1116.0, fy: 1101.8, ox: 435.7, oy: 351.6, skew: 2.0}\n"
                                       "rotation: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\nsign_rule: points\n")
    assert load_intrinsics(dec).skew == 2.0


def test_sample_model_file_reads():
    from pathlib import Path

    m = load_model(Path(__file__).resolve().parents[2] / ROOT_SAMPLE)
    assert len(m.zoom_table) == 5 and m.pan_units.range == (-1.0, 1.0)
    assert 1436 < m.intrinsics_at(0.1).fx < 4137


def test_zoom_outside_table_refused_naming_file(tmp_path, model):
    p = _write(tmp_path, "m.yaml", dumps_ptzcal(model))
    with pytest.raises(InputError, match="outside the zoom table") as exc:
        load_intrinsics(p, zoom=7.0)
    assert str(p) in str(exc.value)
    assert load_intrinsics(p, zoom=7.0, extrapolate=True).fx > 6000


GOOD = """ptzcal_model: 1
camera_name: c
image_width: 640
image_height: 480
intrinsics: {fx: 800, fy: 800, ox: 320, oy: 240, skew: 0}
distortion: {model: plumb_bob, coefficients: [-0.1, 0.01, 0, 0, 0]}
ptz:
  pan: {scale_deg_per_unit: 170, offset_deg: 0, direction: 1, range: [-1, 1]}
  zoom:
  - {zoom: 0, fx: 800, fy: 800, ox: 320, oy: 240}
  - {zoom: 1, fx: 1600, fy: 1600, ox: 320, oy: 240}
  - {zoom: 2, fx: 3200, fy: 3200, ox: 320, oy: 240}
"""


@pytest.mark.parametrize("old, new, key, reason", [
    ("  - {zoom: 2, fx: 3200,", "  - {zoom: 2, fx: abc,", "ptz.zoom[2].fx", "must be a number"),
    ("  - {zoom: 2, fx: 3200, fy: 3200,", "  - {zoom: 2, fx: 3200,", "ptz.zoom[2]", "missing key fy"),
    ("intrinsics: {fx: 800, fy: 800, ox: 320,", "intrinsics: {fx: 800, fy: 800,", "intrinsics", "missing key"),
    ("model: plumb_bob", "model: fisheye", "distortion.model", "unknown distortion model"),
    ("coefficients: [-0.1, 0.01, 0, 0, 0]", "coefficients: [-0.1, 0.01, 0]", "distortion.coefficients",
     "needs 4 or 5"),
    ("scale_deg_per_unit: 170", "scale_deg_per_unit: -170", "ptz.pan.scale_deg_per_unit", "direction"),
    ("direction: 1", "direction: left", "ptz.pan.direction", "must be 1 or -1"),
    ("range: [-1, 1]", "range: [1]", "ptz.pan.range", "[min, max]"),
    ("ptzcal_model: 1", "ptzcal_model: 7", "ptzcal_model", "unsupported schema version"),
    ("image_width: 640", "image_width: 640.5", "image_width", "positive integer"),
    ("  - {zoom: 1, fx: 1600", "  - {zoom: 0, fx: 1600", "ptz.zoom", "appears twice"),
    ("  zoom:\n", "  zoom: 3\n  old:\n", "ptz.zoom", "list of zoom steps"),
])
def test_broken_model_files_name_file_and_key(tmp_path, old, new, key, reason):
    assert old in GOOD
    p = _write(tmp_path, "broken.yaml", GOOD.replace(old, new, 1))
    with pytest.raises(InputError) as exc:
        load_model(p)
    assert exc.value.key == key and exc.value.source == str(p)
    assert reason in str(exc.value) and str(p) in str(exc.value)


def test_good_model_file_reads(tmp_path):
    m = load_model(_write(tmp_path, "good.yaml", GOOD))
    assert m.intrinsics_at(1.5).fx == pytest.approx(2400, rel=0.1)


@pytest.mark.parametrize("text, reason", [
    ("%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 2. ]\n",
     "opencv-matrix has 2 values for 3x3"),
    ("%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 2\n   cols: 2\n   dt: d\n   data: [ 1., 0., 0., 1. ]\n",
     "must hold 9 numbers"),
    ("%YAML:1.0\n---\ncamera_matrix: !!python/object:os.system\n   rows: 3\n", "cannot parse OpenCV YAML"),
    ("camera_matrix: {rows: 3, cols: 3, data: [1, 0, 1, 0, x, 1, 0, 0, 1]}\n", "must hold numeric"),
    ("camera_matrix: {rows: 3, cols: 3, data: [800, 0, 320, 0, 800, 240, 0, 0, 1]}\ndistortion_model: equidistant\n"
     "distortion_coefficients: {rows: 1, cols: 4, data: [0.1, 0, 0, 0]}\n", "unsupported distortion"),
    ("image_width: 640\n", "no intrinsics found"),
])
def test_broken_foreign_files(tmp_path, text, reason):
    p = _write(tmp_path, "bad.yml", text)
    with pytest.raises(InputError, match=reason) as exc:
        load_model(p)
    assert str(p) in str(exc.value)


def test_ros_export_fits_opencv_distortion_to_ros_models():
    """camera_info's rational_polynomial holds 8 terms and plumb_bob 5: OpenCV's 12-term model with zero
    thin-prism terms is cut to 8, a 4-term model padded to 5, and non-zero extra terms are refused."""
    base = dict(fx=1000, fy=1000, ox=640, oy=480, image_width=1280, image_height=960)
    twelve = (0.1, 0.01, 0.001, -0.002, 0.003, 0.1, 0.02, 0.003, 0, 0, 0, 0)
    ros = yaml.safe_load(dumps_ros(Intrinsics(**base, distortion_model="rational_polynomial", distortion=twelve)))
    assert ros["distortion_model"] == "rational_polynomial"
    assert ros["distortion_coefficients"]["data"] == list(twelve[:8])
    four = (0.1, 0.01, 0.001, -0.002)
    ros = yaml.safe_load(dumps_ros(Intrinsics(**base, distortion_model="plumb_bob", distortion=four)))
    assert ros["distortion_coefficients"]["data"] == [*four, 0.0]
    prism = twelve[:8] + (0.01, 0, 0, 0)
    with pytest.raises(InputError, match="cannot hold"):
        dumps_ros(Intrinsics(**base, distortion_model="rational_polynomial", distortion=prism))


# ---------------------------------------------------------------------------------------------------
# continuous pan in the model file (issue 11 item 4)

def _model_text(pan: str) -> str:
    return ("ptzcal_model: 1\nimage_width: 1280\nimage_height: 720\n"
            "intrinsics: {fx: 1000.0, fy: 1000.0, ox: 639.5, oy: 359.5}\n" f"ptz:\n  pan: {pan}\n")


def test_continuous_pan_is_read_honoured_and_written_back(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text(_model_text("{scale_deg_per_unit: 0.01, range: [0, 35999], continuous: true}"))
    m = load_model(p)
    assert m.pan_units.continuous and float(m.pan_units.device_from_deg(390.42)) == pytest.approx(3042.0)
    again = tmp_path / "again.yaml"
    again.write_text(dumps_ptzcal(m))
    assert yaml.safe_load(again.read_text())["ptz"]["pan"]["continuous"] is True
    assert load_model(again).pan_units == m.pan_units


@pytest.mark.parametrize("pan, key, reason", [
    ("{scale_deg_per_unit: 0.01, range: [0, 35999], continous: true}", "ptz.pan.continous", "unknown key"),
    ("{scale_deg_per_unit: 0.01, range: [0, 35999], continuous: 1}", "ptz.pan.continuous", "true or false"),
    ("{scale_deg_per_unit: 0.01, range: [0, 9000], continuous: true}", "ptz.pan.range", "one turn"),
])
def test_bad_continuous_pan_is_refused_naming_the_key(tmp_path, pan, key, reason):
    p = tmp_path / "m.yaml"
    p.write_text(_model_text(pan))
    with pytest.raises(InputError, match=reason) as exc:
        load_model(p)
    assert exc.value.key == key and exc.value.source == str(p)


def test_continuous_tilt_is_refused(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text(_model_text("{scale_deg_per_unit: 0.01}") + "  tilt: {scale_deg_per_unit: 0.01, continuous: true}\n")
    with pytest.raises(InputError, match="tilt axis cannot be continuous") as exc:
        load_model(p)
    assert exc.value.key == "ptz.tilt.continuous"


# ---------------------------------------------------------------------------------------------------
# YAML 1.1 numbers are read as a person means them (issue 12), in every YAML read

@pytest.mark.parametrize("text, want", [
    ("ox: 0400", 400), ("ox: -0400", -400), ("ox: 0400.5", 400.5), ("fx: 1e3", 1000.0), ("fx: 1_000", 1000),
    ("fx: 0x10", 16), ("fx: 1.", 1.0), ("fx: .5", 0.5), ("fx: +12", 12), ("fx: 00", 0),
])
def test_yaml_numbers_are_decimal(text, want):
    from ptzcal.io.text import parse_mapping, parse_opencv_yaml

    for parse in (parse_mapping, lambda t, s: parse_opencv_yaml("%YAML:1.0\n---\n" + t, s)):
        got = next(iter(parse(text + "\n", "f.yaml").values()))
        assert got == want and type(got) is type(want)


@pytest.mark.parametrize("value", ["13:20", "1:30.5", "190:20:30"])
def test_base_60_is_not_a_number(tmp_path, value):
    p = tmp_path / "m.yaml"
    p.write_text(f"intrinsics: {{fx: {value}, fy: 800, ox: 320, oy: 240}}\n")
    with pytest.raises(InputError, match="must be a number") as exc:
        load_model(p)
    assert exc.value.key == "intrinsics.fx"


def test_octal_looking_principal_point_is_decimal(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text("intrinsics: {fx: 800, fy: 800, ox: 0400, oy: 0300}\n")
    assert (load_model(p).intrinsics.ox, load_model(p).intrinsics.oy) == (400.0, 300.0)  # not 256, 192


def test_opencv_two_channel_matrix_is_read(tmp_path):
    # OpenCV's calibration sample writes image points and per-view extrinsics as multi-channel matrices (dt: "2f")
    p = str(tmp_path / "cv.yaml")
    fs = cv2.FileStorage(p, cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 640)
    fs.write("image_height", 480)
    fs.write("camera_matrix", np.array([[800.0, 0, 320], [0, 800, 240], [0, 0, 1]]))
    fs.write("distortion_coefficients", np.array([[-0.2], [0.1], [0.0], [0.0], [0.0]]))
    fs.write("image_points", np.arange(24, dtype=np.float32).reshape(3, 4, 2))
    fs.release()
    from ptzcal.io.text import read_mapping

    assert read_mapping(p)["image_points"].shape == (3, 4, 2)
    assert load_intrinsics(p).distortion[0] == -0.2


# ---------------------------------------------------------------------------------------------------
# export injection (issue 12): every string escaped, every export read back by its own reader

HOSTILE_NAMES = ['dome"\nfx: 1600', 'a"b\ncamera_matrix: !!opencv-matrix', "it's", "back\\slash\\", "# comment",
                 "&anchor *alias", "!!python/object:os.system", "{fx: 1600}", "- 1", "---", "...", "%YAML:1.0",
                 "tab\there", "cr\rhere", "123", "true", "null", "", " padded ", "caméra ☃", "x" * 3000]


@pytest.mark.parametrize("name", HOSTILE_NAMES, ids=range(len(HOSTILE_NAMES)))
def test_exports_escape_the_camera_name(tmp_path, camera, name):
    m = PTZModel(camera_name=name, image_width=640, image_height=480, intrinsics=camera)
    cv_path = tmp_path / "cv.yaml"
    cv_path.write_text(dumps_opencv(m))
    fs = cv2.FileStorage(str(cv_path), cv2.FILE_STORAGE_READ)  # OpenCV's own reader
    assert fs.getNode("camera_name").string() == name
    np.testing.assert_array_equal(fs.getNode("camera_matrix").mat(), camera.K)
    fs.release()
    ros = yaml.safe_load(dumps_ros(m))  # ROS reads camera_info with yaml
    assert ros["camera_name"] == name and ros["camera_matrix"]["data"] == camera.K.ravel().tolist()
    for text in (dumps_opencv(m), dumps_ros(m), dumps_ptzcal(m), dumps_ptzcal(m, fmt="json")):
        p = tmp_path / "again.yaml"
        p.write_text(text)
        again = load_model(p)  # ptzcal's reader
        assert again.camera_name == name and again.intrinsics == camera


@pytest.mark.parametrize("name", ["bell\x07", "nul\x00", "nel\x85", "ls\u2028"])
def test_opencv_export_refuses_what_filestorage_cannot_hold(tmp_path, camera, name):
    m = PTZModel(camera_name=name, intrinsics=camera)
    with pytest.raises(InputError, match="cannot hold") as exc:
        dumps_opencv(m)
    assert exc.value.key == "camera_name"
    assert yaml.safe_load(dumps_ros(m))["camera_name"] == name  # YAML escapes them


def test_a_decompose_output_with_vector_standard_errors_is_an_intrinsics_file(tmp_path):
    """decompose writes standard errors of the centre and translation as 3-lists: the reader takes them
    (each coordinate's error checked), so that its output works as --intrinsics (README, docs/decompose.md)."""
    path = tmp_path / "cam.yaml"
    path.write_text("intrinsics: {fx: 1000.0, fy: 1000.0, ox: 640.0, oy: 480.0, skew: 0.0}\n"
                    "image_width: 1280\nimage_height: 960\n"
                    "standard_errors: {fx: 4.6, camera_center: [0.006, 0.0056, 0.0084]}\n")
    m = load_model(path)
    assert m.intrinsics.fx == 1000.0 and m.standard_errors["camera_center"] == [0.006, 0.0056, 0.0084]
    path.write_text(path.read_text().replace("0.0056", "-1"))
    with pytest.raises(InputError, match=r"standard_errors\.camera_center\[1\]"):
        load_model(path)
