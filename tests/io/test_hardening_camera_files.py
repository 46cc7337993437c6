"""Property-based hardening of the camera-file readers (issue 7): ptzcal model files, ``decompose`` output,
OpenCV FileStorage YAML (written by cv2.FileStorage) and ROS camera_info (written by ``dumps_ros``), each
mutated key by key with random YAML structures (strings, bools, nulls, nested lists, 10**400, NaN...), OpenCV
``!!opencv-matrix`` nodes with wrong rows/cols/data, random bytes; and the result-file readers of ``model
add-zoom`` / ``model fit-units`` (``zoom_step_from_result``, ``angle_from_result``).

Contract: a valid :class:`PTZModel` / :class:`Intrinsics` / :class:`ZoomStep` (finite, non-zero focal lengths
within the model's limits, positive image sizes) or an InputError naming the file; nothing else escapes, and
no numpy overflow warning is raised on the way (turned into an error here).
"""

from __future__ import annotations

import copy
import os
import subprocess
import sys
import warnings
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from ptzcal.errors import InputError, PtzcalWarning
from ptzcal.geometry.camera import Intrinsics
from ptzcal.io.camera_files import (
    angle_from_result,
    dumps_ros,
    load_intrinsics,
    load_model,
    model_from_mapping,
    zoom_step_from_result,
)
from ptzcal.io.text import parse_opencv_yaml
from ptzcal.model import MAX_IMAGE_SIDE, MAX_PIXEL_VALUE, MIN_FOCAL_PX, PTZModel, ZoomStep

from .test_hardening_readers import ODD_CELLS, outcome, random_bytes, scratch, write, yaml_scalars, yaml_values

__all__ = ["scratch"]  # the fixture, imported for the tests below

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "samples" / "ptz_model.yaml"


def _decompose_output() -> str:
    rig = subprocess.run([sys.executable, "-m", "ptzcal", "estimate", str(ROOT / "samples" / "rig.txt")],
                         capture_output=True, check=True, cwd=ROOT).stdout
    return subprocess.run([sys.executable, "-m", "ptzcal", "decompose", "-", "--image-size", "1280x960"], input=rig,
                          capture_output=True, check=True, cwd=ROOT).stdout.decode()


def _opencv_output(folder: str) -> str:
    path = os.path.join(folder, "cv.yaml")
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 1280)
    fs.write("image_height", 720)
    fs.write("camera_matrix", np.array([[1436.0, 0, 639.5], [0, 1436.0, 359.5], [0, 0, 1]]))
    fs.write("distortion_coefficients", np.array([[-0.12], [0.05], [0.0], [0.0], [0.0]]))
    fs.write("avg_reprojection_error", 0.31)
    fs.release()
    return Path(path).read_text()


@pytest.fixture(scope="module")
def documents(scratch):
    """name -> text of a valid camera file of each supported kind."""
    sample = SAMPLE.read_text()
    return {"ptzcal": sample, "decompose": _decompose_output(), "opencv": _opencv_output(scratch),
            "ros": dumps_ros(load_model(SAMPLE), zoom=0.0)}


def check_model(m) -> None:
    """``m`` is a PTZModel whose every number is finite and within the model's limits."""
    assert isinstance(m, PTZModel)
    for side in (m.image_width, m.image_height):
        assert side is None or (isinstance(side, int) and 0 < side <= MAX_IMAGE_SIDE)
    cams = ([m.intrinsics] if m.intrinsics is not None else []) + list(m.zoom_table)
    assert cams
    for c in cams:
        vals = np.array([c.fx, c.fy, c.ox, c.oy, c.skew])
        assert np.all(np.isfinite(vals)) and np.all(np.abs(vals) <= MAX_PIXEL_VALUE)
        assert abs(c.fx) >= MIN_FOCAL_PX and abs(c.fy) >= MIN_FOCAL_PX
        assert c.distortion is None or np.all(np.isfinite(c.distortion))
    for u in (m.pan_units, m.tilt_units):
        assert u is None or (np.isfinite(u.scale_deg_per_unit) and u.scale_deg_per_unit > 0
                             and np.isfinite(u.offset_deg) and u.direction in (1, -1))


def check_intrinsics(intr) -> None:
    assert isinstance(intr, Intrinsics)
    assert np.all(np.isfinite(intr.K)) and np.all(np.isfinite(intr.K_inv)) and intr.fx != 0 and intr.fy != 0
    assert np.all(np.isfinite(intr.distortion))


def _quiet(call):
    """``call()`` with ptzcal's own warnings ignored and numpy's overflow/invalid warnings raised as errors."""
    def run():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PtzcalWarning)
            warnings.simplefilter("error", RuntimeWarning)
            return call()
    return run


# ---------------------------------------------------------------------------------------------------
# mutations of valid files


def _paths(node, prefix=()):
    """Every key path in a nested mapping/list document (the root excluded)."""
    out = []
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for k, v in items:
        out.append((*prefix, k))
        out.extend(_paths(v, (*prefix, k)))
    return out


@st.composite
def mutated_mappings(draw, text: str):
    """The YAML document ``text`` with one key (at any depth) deleted, or its value replaced by a random
    structure; sometimes a second key too."""
    data = copy.deepcopy(yaml.safe_load(text))
    for _ in range(draw(st.integers(1, 2))):
        paths = _paths(data)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = data
        for k in path[:-1]:
            parent = parent[k]
        if isinstance(parent, dict) and draw(st.integers(0, 4)) == 0:
            del parent[path[-1]]
        else:
            parent[path[-1]] = draw(yaml_values)
    return data


def _dump(data) -> str:
    return yaml.safe_dump(data, sort_keys=False)


KINDS = ["ptzcal", "decompose", "ros"]


@pytest.mark.parametrize("kind", KINDS)
@given(data=st.data())
def test_mutated_camera_files_load_or_name_the_file(scratch, documents, kind, data):
    doc = data.draw(mutated_mappings(documents[kind]))
    path = write(scratch, _dump(doc))
    m = outcome(_quiet(lambda: load_model(path)), path)
    if m is not None:
        check_model(m)
        zoom = data.draw(st.one_of(st.none(), st.floats(), st.sampled_from([0.0, 0.5, 1.0, 1e308])))
        intr = outcome(_quiet(lambda: m.intrinsics_at(zoom, extrapolate=data.draw(st.booleans()))), path)
        if intr is not None:
            check_intrinsics(intr)


@pytest.mark.parametrize("kind", KINDS)
@given(data=st.data())
def test_mutated_mappings_through_model_from_mapping(documents, kind, data):
    """The same without YAML in between: values YAML cannot write (numpy scalars, tuples, sets)."""
    doc = data.draw(mutated_mappings(documents[kind]))
    if data.draw(st.booleans()) and isinstance(doc, dict) and doc:
        key = data.draw(st.sampled_from(sorted(doc, key=str)))
        doc[key] = data.draw(st.sampled_from([np.float64("nan"), np.int64(3), (1, 2), {1, 2}, np.array([1.0, 2.0]),
                                              np.array([[np.inf]]), np.bool_(True)]))
    m = outcome(_quiet(lambda: model_from_mapping(doc, "cam.yaml")), "cam.yaml") if isinstance(doc, dict) else None
    if m is not None:
        check_model(m)


OPENCV_VALUES = st.one_of(yaml_scalars, yaml_values).map(
    lambda v: yaml.safe_dump(v, default_flow_style=True, width=10**6).strip().removesuffix("...").strip())


@st.composite
def mutated_opencv(draw, text: str):
    """OpenCV FileStorage text with one line's value (a scalar, rows, cols, dt or data of a matrix) replaced, or
    the line deleted, or the ``!!opencv-matrix`` tag moved onto another key."""
    lines = text.splitlines()
    i = draw(st.integers(0, len(lines) - 1))
    how = draw(st.sampled_from(["value", "value", "delete", "tag"]))
    if how == "delete" and i > 1:
        del lines[i]
    elif how == "tag":
        key = lines[i].split(":", 1)[0]
        lines[i] = f"{key}: !!opencv-matrix {draw(OPENCV_VALUES)}" if key.strip() and i > 1 else lines[i]
    elif ":" in lines[i] and i > 0:
        key = lines[i].split(":", 1)[0]
        lines[i] = f"{key}: {draw(OPENCV_VALUES)}"
    return "\n".join(lines) + "\n"


@given(data=st.data())
def test_mutated_opencv_files(scratch, documents, data):
    text = data.draw(mutated_opencv(documents["opencv"]))
    path = write(scratch, text)
    m = outcome(_quiet(lambda: load_model(path)), path)
    if m is not None:
        check_model(m)
        check_intrinsics(m.intrinsics)


@given(rows=st.one_of(st.integers(-3, 5), st.sampled_from(ODD_CELLS)),
       cols=st.one_of(st.integers(-3, 5), st.sampled_from(ODD_CELLS)),
       data=st.lists(st.one_of(st.floats().map(repr), st.sampled_from(ODD_CELLS)), max_size=10).map(
           lambda cells: "[ " + ", ".join(cells) + " ]"))
def test_opencv_matrix_wrong_rows_cols_data(rows, cols, data):
    text = (f"%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d\n"
            f"   data: {data}\n")
    got = outcome(lambda: parse_opencv_yaml(text, "cv.yaml"), "cv.yaml")
    if got is not None:
        K = got["camera_matrix"]
        if isinstance(K, np.ndarray):
            assert K.ndim == 2 and K.dtype == np.float64 and np.all(np.isfinite(K))  # rows/cols as YAML reads them
        m = outcome(_quiet(lambda: model_from_mapping(got, "cv.yaml")), "cv.yaml")
        if m is not None:
            check_intrinsics(m.intrinsics)


@given(text=st.one_of(st.text(max_size=200).map(lambda t: "%YAML:1.0\n---\n" + t), st.text(max_size=200)))
def test_parse_opencv_yaml_random_text(text):
    got = outcome(lambda: parse_opencv_yaml(text, "cv.yaml"), "cv.yaml")
    assert got is None or isinstance(got, dict)


CONSTRUCTOR_ERRORS = ["2001-02-30", "!!int abc", "!!float abc", "1" * 5000]


@pytest.mark.parametrize("value", CONSTRUCTOR_ERRORS, ids=["Feb 30", "int tag", "float tag", "5000 digits"])
def test_opencv_yaml_constructor_errors_are_input_errors(value):
    with pytest.raises(InputError, match="cv.yaml: cannot parse OpenCV YAML"):
        parse_opencv_yaml(f"%YAML:1.0\n---\nfx: {value}\n", "cv.yaml")


@pytest.mark.parametrize("value", CONSTRUCTOR_ERRORS, ids=["Feb 30", "int tag", "float tag", "5000 digits"])
def test_parse_mapping_constructor_errors(value):
    from ptzcal.io.text import parse_mapping

    with pytest.raises(InputError, match="m.yaml: cannot parse YAML/JSON: a value cannot be read"):
        parse_mapping(f"fx: {value}\n", "m.yaml")


@given(content=random_bytes, zoom=st.one_of(st.none(), st.floats()), extrapolate=st.booleans())
def test_load_intrinsics_random_bytes(scratch, content, zoom, extrapolate):
    path = write(scratch, content)
    intr = outcome(_quiet(lambda: load_intrinsics(path, zoom=zoom, extrapolate=extrapolate)), path)
    if intr is not None:
        check_intrinsics(intr)


@given(zoom=st.one_of(st.floats(), st.sampled_from([0.0, 0.25, 1.0, -1e308, 1e308])), extrapolate=st.booleans())
def test_load_intrinsics_sample_at_any_zoom(zoom, extrapolate):
    intr = outcome(_quiet(lambda: load_intrinsics(SAMPLE, zoom=zoom, extrapolate=extrapolate)), str(SAMPLE))
    if intr is not None:
        check_intrinsics(intr)


@pytest.mark.parametrize("edit, key", [
    ({"image_size": ["a", 2]}, "image_size"),  # ValueError
    ({"image_size": [None, 2]}, "image_size"),  # TypeError
    ({"image_size": [640]}, "image_size"),  # was ignored
    ({"image_size": [10**400, 2]}, "image_size"),
    ({"image_width": 1e308}, "image_width"),
    ({"intrinsics": {"fx": 10**400, "fy": 1, "ox": 1, "oy": 1}}, "intrinsics.fx"),  # OverflowError
    ({"intrinsics": {"fx": 5e-324, "fy": 1, "ox": 1, "oy": 1}}, "intrinsics.fx"),  # K_inv was inf/NaN
    ({"intrinsics": {"fx": 1, "fy": 1, "ox": 1e308, "oy": 1}}, "intrinsics.ox"),
    ({"distortion": {"model": [1], "coefficients": [0] * 5}}, "distortion.model"),  # TypeError
    ({"distortion": {"model": "plumb_bob", "coefficients": ["1", 0, 0, 0, 0]}}, "distortion.coefficients"),
    ({"distortion": {"model": "plumb_bob", "coefficients": [1e300, 0, 0, 0, 0]}}, "distortion.coefficients"),
    ({"ptz": {"pan": {"scale_deg_per_unit": 5e-324}}}, "scale_deg_per_unit"),
    ({"ptz": {"zoom": [{"zoom": 0, "fx": 1e-300, "fy": 1, "ox": 1, "oy": 1}]}}, "ptz.zoom[0].fx"),
    ({"ptz": {"zoom": 0}}, "ptz.zoom"),  # was read as an empty table
])
def test_bad_values_in_a_ptzcal_file(scratch, edit, key):
    data = yaml.safe_load(SAMPLE.read_text())
    data.update(edit)
    path = write(scratch, _dump(data))
    with pytest.raises(InputError, match=rf"{path}: key '[^']*{key.replace('[', '.').replace(']', '.')}"):
        _quiet(lambda: load_model(path))()


@pytest.mark.parametrize("edit, key", [
    ({"camera_matrix": {"rows": 3, "cols": 3, "data": [True] * 9}}, "camera_matrix"),
    ({"camera_name": [1]}, "camera_name"),
    ({"avg_reprojection_error": -1.0}, "avg_reprojection_error"),
    ({"image_width": None}, "image_width"),  # the missing one
])
def test_bad_values_in_an_opencv_mapping(edit, key):
    data = {"camera_matrix": [[800, 0, 320], [0, 800, 240], [0, 0, 1]], "image_width": 640, "image_height": 480}
    data.update(edit)
    with pytest.raises(InputError, match=f"cam.yaml: key '{key}'"):
        model_from_mapping(data, "cam.yaml")


# ---------------------------------------------------------------------------------------------------
# result files of model add-zoom / fit-units

PAN_RESULT = {"pan_deg": 10.0, "tilt_deg": 1.0, "focal_px": 1500.0, "principal_point": [640.0, 360.0],
              "standard_errors": {"focal_px": 2.0, "pan_deg": 0.01}, "rms_px": 0.4}


@pytest.mark.parametrize("kind", ["pan", "ptzcal", "decompose", "ros"])
@given(data=st.data())
def test_zoom_step_from_mutated_results(documents, kind, data):
    base = load_model(SAMPLE).replace(zoom_table=())
    text = _dump(PAN_RESULT) if kind == "pan" else documents[kind]
    doc = data.draw(mutated_mappings(text))
    zoom = data.draw(st.one_of(st.floats(-10, 10), st.sampled_from([0.0, 2.0])))
    step = outcome(_quiet(lambda: zoom_step_from_result(doc, "r.yaml", zoom, base)), "r.yaml")
    if step is not None:
        assert isinstance(step, ZoomStep)
        vals = np.array([step.zoom, step.fx, step.fy, step.ox, step.oy, step.skew])
        assert np.all(np.isfinite(vals)) and abs(step.fx) >= MIN_FOCAL_PX and abs(step.fy) >= MIN_FOCAL_PX
        assert np.all(np.abs(vals[1:]) <= MAX_PIXEL_VALUE)


def test_zoom_step_from_a_pan_result_without_image_height():
    base = PTZModel(image_width=640, intrinsics=None, zoom_table=(ZoomStep(0, 800, 800, 320, 240),))
    with pytest.raises(InputError, match="r.yaml: the pan result has no principal_point"):
        zoom_step_from_result({"focal_px": 1000.0}, "r.yaml", 1.0, base)  # was (None - 1) / 2: a TypeError


@given(data=st.data())
def test_angle_from_mutated_results(data):
    doc = data.draw(mutated_mappings(_dump(PAN_RESULT)))
    angle = outcome(lambda: angle_from_result(doc, "pan_deg", "p.yaml"), "p.yaml")
    assert angle is None or (isinstance(angle, float) and np.isfinite(angle) and abs(angle) <= 1e6)
