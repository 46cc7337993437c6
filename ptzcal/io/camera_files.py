"""Camera files: one reader for every command's ``--intrinsics``.

Accepted (detected from content, not from the file name):
- ptzcal files and ``decompose`` output: an ``intrinsics`` mapping {fx, fy, ox, oy, skew}, optional
  ``image_width`` / ``image_height`` (or ``image_size: [w, h]``) and ``distortion`` {model, coefficients};
- OpenCV FileStorage YAML (``%YAML:1.0``, ``!!opencv-matrix``) with ``camera_matrix`` /
  ``distortion_coefficients`` (or OpenCV sample names ``M1`` / ``D1``, ``K`` / ``D``, ``cameraMatrix``);
- ROS camera_info YAML (camera_calibration_parsers): matrices as {rows, cols, data}.

PyYAML cannot read OpenCV's header and tag by itself: :func:`parse_opencv_yaml` drops the
``%YAML:1.0`` directive and maps ``!!opencv-matrix`` to a numpy array, still with a safe loader.
"""

from __future__ import annotations

import re

import numpy as np
import yaml

from ..errors import InputError
from ..geometry.camera import Intrinsics
from .text import parse_mapping, read_text, source_name


class _OpenCVLoader(yaml.SafeLoader):
    """SafeLoader that also understands OpenCV's ``!!opencv-matrix`` (and ``!!opencv-nd-matrix``)."""


def _construct_opencv_matrix(loader, node):
    m = loader.construct_mapping(node, deep=True)
    try:
        rows, cols = int(m["rows"]), int(m["cols"])
        data = np.asarray(m["data"], dtype=np.float64)
    except (KeyError, TypeError, ValueError):
        raise yaml.constructor.ConstructorError(
            None, None, "opencv-matrix needs numeric rows, cols and data", node.start_mark) from None
    if data.size != rows * cols:
        raise yaml.constructor.ConstructorError(
            None, None, f"opencv-matrix has {data.size} values for {rows}x{cols}", node.start_mark)
    return data.reshape(rows, cols)


_OpenCVLoader.add_constructor("tag:yaml.org,2002:opencv-matrix", _construct_opencv_matrix)


def parse_opencv_yaml(text: str, source: str) -> dict:
    """Parse OpenCV FileStorage YAML text into a mapping (matrices as float arrays)."""
    body = re.sub(r"^%YAML[:\s]1\.\d+[^\n]*\n", "", text.lstrip(), count=1)
    try:
        data = yaml.load(body, Loader=_OpenCVLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 2 if mark is not None else None  # +1 for 1-based, +1 for the header
        problem = getattr(exc, "problem", None) or "invalid OpenCV YAML"
        raise InputError(f"cannot parse OpenCV YAML: {problem}", source=source, line=line) from None
    if not isinstance(data, dict):
        raise InputError("expected an OpenCV FileStorage mapping", source=source)
    return data


def _matrix(value, key: str, source: str, size: int | None = None) -> np.ndarray:
    """A matrix value: ndarray (OpenCV), {rows, cols, data} (ROS/OpenCV), or nested lists."""
    if isinstance(value, dict) and "data" in value:
        try:
            data = np.asarray(value["data"], dtype=np.float64)
            rows, cols = int(value.get("rows", 1)), int(value.get("cols", data.size))
        except (TypeError, ValueError):
            raise InputError("matrix must hold numeric rows, cols and data", source=source, key=key) from None
        if data.size != rows * cols:
            raise InputError(f"matrix has {data.size} values for rows={rows}, cols={cols}",
                             source=source, key=key)
        arr = data.reshape(rows, cols)
    else:
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise InputError("must hold numbers only", source=source, key=key) from None
    if size is not None and arr.size != size:
        raise InputError(f"must hold {size} numbers, got {arr.size}", source=source, key=key)
    if not np.all(np.isfinite(arr)):
        raise InputError("holds a non-finite value", source=source, key=key)
    return arr


def _image_size(data: dict, source: str) -> tuple[int | None, int | None]:
    if "image_size" in data and isinstance(data["image_size"], (list, tuple)) and len(data["image_size"]) == 2:
        return int(data["image_size"][0]), int(data["image_size"][1])
    w, h = data.get("image_width"), data.get("image_height")
    for key, v in (("image_width", w), ("image_height", h)):
        if v is not None and (not isinstance(v, (int, float)) or isinstance(v, bool)):
            raise InputError(f"must be a positive integer, got {v!r}", source=source, key=key)
    return (int(w) if w is not None else None, int(h) if h is not None else None)


_DIST_MODELS = {5: "plumb_bob", 4: "plumb_bob", 8: "rational_polynomial", 12: "rational_polynomial",
                14: "rational_polynomial"}


def intrinsics_from_mapping(data: dict, source: str) -> Intrinsics:
    """Intrinsics from a parsed mapping of any supported camera format."""
    w, h = _image_size(data, source)
    if isinstance(data.get("intrinsics"), dict):
        intr = data["intrinsics"]
        missing = [k for k in ("fx", "fy", "ox", "oy") if k not in intr]
        if missing:
            raise InputError(f"missing {', '.join(missing)}", source=source, key="intrinsics")
        for k in ("fx", "fy", "ox", "oy", "skew"):
            v = intr.get(k, 0.0)
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                raise InputError(f"must be a number, got {v!r}", source=source, key=f"intrinsics.{k}")
        dist = data.get("distortion") or {}
        coeffs = tuple(_matrix(dist.get("coefficients", []), "distortion.coefficients", source).ravel()) \
            if isinstance(dist, dict) else ()
        model = dist.get("model", "none") if isinstance(dist, dict) else "none"
        try:
            return Intrinsics(fx=intr["fx"], fy=intr["fy"], ox=intr["ox"], oy=intr["oy"],
                              skew=intr.get("skew", 0.0), image_width=w, image_height=h,
                              distortion_model=model if coeffs else "none", distortion=coeffs)
        except InputError as exc:
            raise exc.with_source(source) from None
    for kkey, dkey in (("camera_matrix", "distortion_coefficients"), ("M1", "D1"), ("K", "D"),
                       ("cameraMatrix", "distCoeffs"), ("camera_matrix", "dist_coeffs")):
        if kkey in data:
            K = _matrix(data[kkey], kkey, source, size=9).reshape(3, 3)
            coeffs: tuple = ()
            if dkey in data and data[dkey] is not None:
                coeffs = tuple(_matrix(data[dkey], dkey, source).ravel())
            model = data.get("distortion_model") or (_DIST_MODELS.get(len(coeffs), "plumb_bob") if coeffs
                                                     else "none")
            if coeffs and not np.any(coeffs):
                coeffs, model = (), "none"
            try:
                return Intrinsics.from_K(K, image_width=w, image_height=h, distortion_model=str(model),
                                         distortion=coeffs)
            except InputError as exc:
                raise InputError(exc.reason, source=source, key=kkey) from None
    raise InputError("no intrinsics found (expected an 'intrinsics' mapping, or 'camera_matrix' as in "
                     "OpenCV and ROS camera files)", source=source)


def load_intrinsics(path) -> Intrinsics:
    """Read intrinsics from any supported camera file (or ``-``)."""
    source = source_name(path)
    return intrinsics_from_mapping(parse_mapping(read_text(path), source), source)
