"""Camera files: one reader for every command's ``--intrinsics``.

Accepted (detected from content, not from the file name):
- ptzcal files and ``decompose`` output: an ``intrinsics`` mapping {fx, fy, ox, oy, skew}, optional
  ``image_width`` / ``image_height`` (or ``image_size: [w, h]``) and ``distortion`` {model, coefficients};
- OpenCV FileStorage YAML (``%YAML:1.0``, ``!!opencv-matrix``) with ``camera_matrix`` /
  ``distortion_coefficients`` (or OpenCV sample names ``M1`` / ``D1``, ``K`` / ``D``, ``cameraMatrix``);
- ROS camera_info YAML (camera_calibration_parsers): matrices as {rows, cols, data}.

Everything is read into a :class:`ptzcal.model.PTZModel` by :func:`load_model` (a plain camera file
becomes a model without zoom table or device units); :func:`load_intrinsics` evaluates it at a zoom
value. Writers: :func:`dumps_ptzcal` (the schema of ``docs/model-file.md``), :func:`dumps_opencv`,
:func:`dumps_ros`. Every value is validated on read, and errors name the file and the key, e.g.
``model.yaml: key 'ptz.zoom[2].fx': must be a number, got 'abc'``.

PyYAML cannot read OpenCV's header and tag by itself: :func:`parse_opencv_yaml` drops the
``%YAML:1.0`` directive and maps ``!!opencv-matrix`` to a numpy array, still with a safe loader.
"""

from __future__ import annotations

import re
import warnings
from datetime import datetime, timezone

import numpy as np

from .. import __version__
from ..errors import InputError, PtzcalWarning
from ..geometry.camera import DISTORTION_MODELS, Intrinsics, distortion_model_for
from ..geometry.limits import MAX_ANGLE_DEG
from ..model import (
    MAX_IMAGE_SIDE,
    SCHEMA_VERSION,
    PTZModel,
    UnitMapping,
    ZoomStep,
    finite_number,
    model_from_intrinsics,
)
from .atomic import write_text
from .mount_file import mapping_from_mount, mount_from_mapping
from .output import dumps, to_builtin
from .text import count_value, get_array, integer_value, parse_mapping, read_text, source_name


def matrix_from_value(value, key: str, source: str, size: int | None = None) -> np.ndarray:
    """A matrix value: ndarray (OpenCV), {rows, cols, data} (ROS/OpenCV), or nested lists."""
    if isinstance(value, dict) and "data" in value:
        try:
            data = get_array({key: value["data"]}, key, None, source)
        except InputError as exc:
            if not exc.reason.startswith("must hold numbers"):
                raise
            raise InputError(f"matrix must hold numeric rows, cols and data: data {exc.reason}", source=source,
                             key=key) from None
        rows, cols = count_value(value.get("rows", 1)), count_value(value.get("cols", data.size))
        if rows is None or cols is None:
            raise InputError(f"matrix must hold numeric rows, cols and data: rows and cols must be integers >= 0, "
                             f"got rows={value.get('rows')!r:.40}, cols={value.get('cols')!r:.40}", source=source,
                             key=key)
        if data.size != rows * cols:
            raise InputError(f"matrix has {data.size} values for rows={rows}, cols={cols}",
                             source=source, key=key)
        arr = data.reshape(rows, cols)
    else:
        arr = get_array({key: value}, key, None, source)
    if size is not None and arr.size != size:
        raise InputError(f"must hold {size} numbers, got {arr.size}", source=source, key=key)
    return arr


def _side(v) -> bool:
    """``v`` is an image side in pixels: a positive integer (640.0 is 640) up to MAX_IMAGE_SIDE."""
    n = integer_value(v)
    return n is not None and 0 < n <= MAX_IMAGE_SIDE


# ---------------------------------------------------------------------------------------------------
# foreign camera files: OpenCV FileStorage, ROS 1 / ROS 2 camera_info, Kalibr camchain

#: THE table of camera-parameter keys ptzcal reads from OpenCV, ROS and Kalibr files (docs/model-file.md lists it):
#: what the value means -> every spelling real tools write. Two spellings of one meaning in one file must agree
#: (else the file is refused naming both); a key outside this table and :data:`NOT_CAMERA_KEYS` that looks like a
#: camera parameter (:data:`LOOKS_LIKE_CAMERA`) is refused naming it: nothing is ever dropped.
CAMERA_KEYS = {
    "camera_matrix": ("camera_matrix", "cameraMatrix", "K", "k", "M1", "intrinsics"),  # Kalibr: [fu, fv, pu, pv]
    "distortion": ("distortion_coefficients", "dist_coeffs", "dist_coeff", "distCoeffs", "D", "d", "D1",
                   "distortion_coeffs"),
    "distortion_model": ("distortion_model",),
    "image_width": ("image_width", "width"),
    "image_height": ("image_height", "height"),
    "image_size": ("image_size", "resolution"),  # [width, height]
    "camera_name": ("camera_name",),
    "rms_px": ("avg_reprojection_error", "reprojection_rms_px"),
    "camera_model": ("camera_model",),  # Kalibr: pinhole only
}

#: keys of those files that are read and checked but are not the camera's intrinsics, with why
NOT_CAMERA_KEYS = {
    # ROS: the rectified view (the camera itself is K and D), and the message header
    "rectification_matrix": "rectified view", "projection_matrix": "rectified view", "R": "rectified view",
    "P": "rectified view", "r": "rectified view", "p": "rectified view", "header": "message header",
    # OpenCV's calibration sample: the calibration run, not the camera
    "calibration_time": "run", "nr_of_frames": "run", "nframes": "run", "board_width": "run",
    "board_height": "run", "square_size": "run", "marker_size": "run", "flags": "run", "fix_aspect_ratio": "run",
    "aspectRatio": "run", "per_view_reprojection_errors": "run", "extrinsic_parameters": "run",
    "image_points": "run", "grid_points": "run",
    # Kalibr: poses and topics
    "rostopic": "topic", "T_cam_imu": "pose", "T_cn_cnm1": "pose", "timeshift_cam_imu": "time",
    "cam_overlaps": "topology",
    # ptzcal's own export
    "zoom": "the zoom value the camera was exported at",
}

#: refused unless trivial: the camera is not the one the matrices describe
_REFUSED_UNLESS = {
    "binning_x": (lambda v: v in (0, 1), "binned images: give the intrinsics of the binned image"),
    "binning_y": (lambda v: v in (0, 1), "binned images: give the intrinsics of the binned image"),
    "fisheye_model": (lambda v: v in (0, False), "a fisheye calibration: ptzcal has no fisheye model"),
}

#: a key that looks like a camera parameter (refused unless ptzcal reads it)
LOOKS_LIKE_CAMERA = re.compile(r"(?i)dist|camera|intrinsic|focal|principal|coeff|skew|width|height|resolution"
                               r"|image_?size|^f[xy]$|^c[xy]$|^[kdmp][0-9]*$|^[kp][0-9]$|lens|model")

#: distortion model names of the files ptzcal reads -> ptzcal's (ROS) names; None: recognised and refused
DISTORTION_MODEL_NAMES = {"plumb_bob": "plumb_bob", "rational_polynomial": "rational_polynomial", "none": "none",
                          "radtan": "plumb_bob", "equidistant": None, "fisheye": None, "fov": None,
                          "kannala_brandt": None}

_SECOND_CAMERA = ("M2", "D2", "cam1")


def _spelling(data: dict, role: str, source: str, prefix: str = ""):
    """(key, value) of ``role`` (:data:`CAMERA_KEYS`) in ``data``, or (None, None); two spellings must agree."""
    present = [k for k in CAMERA_KEYS[role] if data.get(k) is not None]
    if not present:
        return None, None
    first = present[0]
    for other in present[1:]:
        if not _agree(data[first], data[other]):
            raise InputError(f"{prefix}{first} and {prefix}{other} are both given and differ "
                             f"({_short(data[first])} vs {_short(data[other])}): keep one", source=source,
                             key=f"{prefix}{other}")
    return first, data[first]


def _agree(a, b) -> bool:
    """Two values of one meaning agree: equal, or numbers equal within 1e-6 relative (rounded copies)."""
    try:
        x = np.asarray(a.get("data") if isinstance(a, dict) else a, dtype=np.float64).ravel()
        y = np.asarray(b.get("data") if isinstance(b, dict) else b, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        return a == b
    return x.shape == y.shape and bool(np.allclose(x, y, rtol=1e-6, atol=1e-9))


def _short(v) -> str:
    if isinstance(v, np.ndarray):
        v = v.ravel().tolist()
    if isinstance(v, dict) and "data" in v:
        v = v["data"]
    return f"{v!r:.50}"


def _check_keys(block: dict, source: str, prefix: str) -> None:
    """Refuse a second camera, a camera the matrices do not describe (binning, region of interest, fisheye), and an
    unknown key that looks like a camera parameter, naming the key."""
    known = {k for keys in CAMERA_KEYS.values() for k in keys} | set(NOT_CAMERA_KEYS) | {"roi"}
    for key, value in block.items():
        name = str(key)
        if name in _SECOND_CAMERA:
            raise InputError(f"a second camera ({name}): ptzcal reads one camera per file; split the file",
                             source=source, key=prefix + name)
        if name in _REFUSED_UNLESS:
            ok, why = _REFUSED_UNLESS[name]
            if not ok(value):
                raise InputError(f"{why} (got {value!r:.40})", source=source, key=prefix + name)
        elif name == "roi" and not _trivial_roi(value, block):
            raise InputError(f"a region of interest ({_short(value)}): give the intrinsics of the full image",
                             source=source, key=prefix + name)
        elif name not in known and LOOKS_LIKE_CAMERA.search(name):
            raise InputError("looks like a camera parameter but ptzcal does not read it (the keys it reads are listed "
                             "in docs/model-file.md): rename or remove it", source=source, key=prefix + name)


def _trivial_roi(roi, block: dict) -> bool:
    """A ROS roi that is the whole image: all zeros, or offsets 0 and the image's width and height."""
    if not isinstance(roi, dict):
        return False
    size = (roi.get("width", 0), roi.get("height", 0))
    full = (block.get("width", block.get("image_width")), block.get("height", block.get("image_height")))
    return roi.get("x_offset", 0) == 0 and roi.get("y_offset", 0) == 0 and size in ((0, 0), full)


def _camera_block(data: dict, source: str) -> tuple[dict, str]:
    """The mapping that holds the camera: the file itself, or the one ``camN`` block of a Kalibr camchain."""
    cams = [k for k in data if re.fullmatch(r"cam[0-9]+", str(k)) and isinstance(data[k], dict)]
    if not cams:
        return data, ""
    if len(cams) > 1:
        raise InputError(f"a camchain of {len(cams)} cameras ({', '.join(map(str, cams))}): ptzcal reads one camera "
                         "per file; keep one camN block", source=source, key=str(cams[1]))
    _check_keys({k: v for k, v in data.items() if k != cams[0]}, source, "")
    return data[cams[0]], f"{cams[0]}."


def _foreign_K(key: str, value, block: dict, source: str, prefix: str) -> np.ndarray:
    """The 3x3 camera matrix of ``block[key]``: a 9-number matrix, or Kalibr's pinhole ``intrinsics: [fu, fv, pu,
    pv]`` (``camera_model: pinhole``)."""
    if key != "intrinsics":
        return matrix_from_value(value, prefix + key, source, size=9).reshape(3, 3)
    model = block.get("camera_model", "pinhole")
    if model != "pinhole":
        raise InputError(f"camera model {model!r}: ptzcal reads pinhole cameras only", source=source,
                         key=prefix + "camera_model")
    fu, fv, pu, pv = matrix_from_value(value, prefix + key, source, size=4).ravel()
    return np.array([[fu, 0.0, pu], [0.0, fv, pv], [0.0, 0.0, 1.0]])


def _distortion_model_name(block: dict, coeffs: tuple, source: str, prefix: str) -> str:
    """The ptzcal distortion model of a foreign file: its ``distortion_model`` (ROS, Kalibr names) or, without one,
    the model of the coefficient count."""
    _, name = _spelling(block, "distortion_model", source, prefix)
    if name is None or name == "":
        return distortion_model_for(len(coeffs))
    if not isinstance(name, str) or name not in DISTORTION_MODEL_NAMES:
        raise InputError(f"unsupported distortion: unknown distortion model {name!r:.40} (ptzcal reads "
                         f"{', '.join(k for k, v in DISTORTION_MODEL_NAMES.items() if v)})", source=source,
                         key=prefix + "distortion_model")
    if DISTORTION_MODEL_NAMES[name] is None:
        raise InputError(f"unsupported distortion: {name} is a fisheye/wide-angle model, which ptzcal does not have "
                         f"(it reads {', '.join(DISTORTION_MODELS)})", source=source, key=prefix + "distortion_model")
    return DISTORTION_MODEL_NAMES[name]


def _foreign_intrinsics(data: dict, source: str) -> tuple[Intrinsics, dict, str] | None:
    """(intrinsics, the camera's mapping, its key prefix) from OpenCV / ROS / Kalibr keys (:data:`CAMERA_KEYS`), or
    None without a camera matrix. Every key is used, checked or refused (:func:`_check_keys`)."""
    block, prefix = _camera_block(data, source)
    _check_keys(block, source, prefix)
    kkey, kval = _spelling(block, "camera_matrix", source, prefix)
    if kkey is None:
        return None
    K = _foreign_K(kkey, kval, block, source, prefix)
    dkey, dval = _spelling(block, "distortion", source, prefix)
    coeffs = () if dkey is None else tuple(matrix_from_value(dval, prefix + dkey, source).ravel())
    model = _distortion_model_name(block, coeffs, source, prefix)
    if coeffs and not np.any(coeffs):
        coeffs, model = (), "none"
    w, h = _image_size(block, source, prefix)
    try:
        intr = Intrinsics.from_K(K, image_width=w, image_height=h, distortion_model=model, distortion=coeffs)
    except InputError as exc:
        if (exc.key or "").startswith("distortion"):  # the model name or the coefficient count
            raise InputError(f"unsupported distortion: {exc.reason}", source=source,
                             key=prefix + ("distortion_model" if "distortion_model" in block else dkey)) from None
        raise InputError(exc.reason, source=source, key=prefix + kkey) from None
    return intr, block, prefix


def _image_size(data: dict, source: str, prefix: str = "") -> tuple[int | None, int | None]:
    """(width, height) from ``image_size`` / ``resolution`` ([w, h]) or ``image_width`` / ``width`` and
    ``image_height`` / ``height``; spellings that disagree are refused naming both."""
    skey, size = _spelling(data, "image_size", source, prefix)
    if size is not None:
        if isinstance(size, np.ndarray):  # an OpenCV matrix
            size = size.ravel().tolist()
        if not isinstance(size, (list, tuple)) or len(size) != 2 or not all(_side(v) for v in size):
            raise InputError(f"must be [width, height], two positive integers (at most {MAX_IMAGE_SIDE}), "
                             f"got {size!r:.60}", source=source, key=prefix + skey)
        size = (int(size[0]), int(size[1]))
    (wkey, w), (hkey, h) = _spelling(data, "image_width", source, prefix), _spelling(data, "image_height", source,
                                                                                     prefix)
    for key, v in ((wkey, w), (hkey, h)):
        if v is not None and not _side(v):
            raise InputError(f"must be a positive integer (at most {MAX_IMAGE_SIDE}), got {v!r:.40}",
                             source=source, key=prefix + key)
    if (w is None) != (h is None):
        raise InputError("image width and height go together (give both or neither)", source=source,
                         key=prefix + ("image_width" if w is None else "image_height"))
    if w is None:
        return size if size is not None else (None, None)
    if size is not None and size != (int(w), int(h)):
        raise InputError(f"{prefix}{skey} {list(size)} and {prefix}{wkey}/{hkey} {int(w)}x{int(h)} are both given and "
                         "differ: keep one", source=source, key=prefix + skey)
    return int(w), int(h)


#: camera values at the top level of a ptzcal file, where they are not read (they belong in ``intrinsics`` or
#: ``distortion``): refused naming the key rather than dropped
MISPLACED_KEYS = ("fx", "fy", "ox", "oy", "cx", "cy", "skew", "k1", "k2", "k3", "k4", "k5", "k6", "p1", "p2",
                  "coefficients")


def _check_agrees_with_intrinsics(data: dict, intr: Intrinsics | None, source: str) -> None:
    """In a ptzcal file: OpenCV / ROS spellings of the camera matrix (3x3) and distortion next to ``intrinsics`` and
    ``distortion`` must say the same (within 1e-6 relative), else the file is refused naming both keys. A 3x4
    ``camera_matrix`` is the projection matrix of ``estimate`` / ``decompose`` output, not K. A camera value at the
    top level (:data:`MISPLACED_KEYS`) is refused naming it."""
    misplaced = next((k for k in MISPLACED_KEYS if k in data), None)
    if misplaced is not None:
        raise InputError("is not read at the top level of a ptzcal file: put it in 'intrinsics' {fx, fy, ox, oy, "
                         "skew} or 'distortion' {model, coefficients}", source=source, key=misplaced)
    for key in CAMERA_KEYS["camera_matrix"][:-1] + CAMERA_KEYS["distortion"]:
        if data.get(key) is None:
            continue
        value = matrix_from_value(data[key], key, source)
        if key == "camera_matrix" and value.size == 12:
            continue
        if intr is None:
            raise InputError("a camera parameter next to a zoom table without 'intrinsics': move it into "
                             "'intrinsics' / 'distortion' or remove it", source=source, key=key)
        if key in CAMERA_KEYS["camera_matrix"]:
            ours, theirs, what = intr.K.ravel(), matrix_from_value(data[key], key, source, size=9).ravel(), "intrinsics"
            theirs = theirs / theirs[8] if theirs[8] != 0 else theirs
        else:
            n = max(value.size, len(intr.distortion))
            ours, theirs, what = np.zeros(n), np.zeros(n), "distortion"
            ours[:len(intr.distortion)], theirs[:value.size] = intr.distortion, value.ravel()
        if not np.allclose(ours, theirs, rtol=1e-6, atol=1e-9):
            raise InputError(f"'{what}' and '{key}' are both given and differ ({_short(ours)} vs {_short(theirs)}): "
                             "keep one", source=source, key=key)


# ---------------------------------------------------------------------------------------------------
# the ptzcal model schema (docs/model-file.md)

_STEP_KEYS = ("zoom", "fx", "fy", "ox", "oy", "skew", "distortion")
_INTRINSICS_FIELDS = ("fx", "fy", "ox", "oy", "skew")


def _number(value, key: str, source: str, positive: bool = False, nonneg: bool = False) -> float:
    """``value`` as a finite float (:func:`ptzcal.model.finite_number`, the one number check), > 0 or >= 0 when
    asked; InputError naming ``source`` and ``key``."""
    try:
        v = finite_number(value, key)
    except InputError as exc:
        raise exc.with_source(source) from None
    if positive and v <= 0:
        raise InputError(f"must be > 0, got {value!r}", source=source, key=key)
    if nonneg and v < 0:
        raise InputError(f"must be >= 0, got {value!r}", source=source, key=key)
    return v


def _mapping(value, key: str, source: str) -> dict:
    if not isinstance(value, dict):
        raise InputError(f"must be a mapping, got {type(value).__name__}", source=source, key=key)
    return value


def _require(d: dict, names, key: str, source: str) -> None:
    missing = [n for n in names if n not in d]
    if missing:
        raise InputError(f"missing key{'s' if len(missing) > 1 else ''} {', '.join(missing)}",
                         source=source, key=key)


def _distortion(value, key: str, source: str) -> tuple[str, tuple[float, ...]]:
    """``{model, coefficients}`` -> (model, coefficients), validated."""
    if value is None:
        return "none", ()
    d = _mapping(value, key, source)
    coeffs = d.get("coefficients")
    if coeffs is None:
        coeffs = []
    n = coeffs.size if isinstance(coeffs, np.ndarray) else len(coeffs) if isinstance(coeffs, list) else None
    model = d.get("model", "none" if n == 0 else None)
    if model is None:
        model = distortion_model_for(n) if n is not None else "none"
    if not isinstance(model, str) or model not in DISTORTION_MODELS:
        raise InputError(f"unknown distortion model {model!r} (expected one of {', '.join(DISTORTION_MODELS)})",
                         source=source, key=f"{key}.model")
    arr = matrix_from_value(coeffs, f"{key}.coefficients", source).ravel()
    if arr.size not in DISTORTION_MODELS[model]:
        want = " or ".join(str(n) for n in DISTORTION_MODELS[model])
        raise InputError(f"distortion model {model} needs {want} coefficients, got {arr.size}",
                         source=source, key=f"{key}.coefficients")
    return str(model), tuple(float(c) for c in arr)


def _errors_block(value, key: str, source: str) -> dict | None:
    """A ``standard_errors`` mapping: name -> non-negative number (or null), or a list of them for a vector
    (``camera_center``, ``translation`` of a decompose output: one error per coordinate)."""
    if value is None:
        return None
    d = _mapping(value, key, source)
    out = {}
    for name, v in d.items():
        if isinstance(v, (list, tuple)):
            out[str(name)] = [_number(x, f"{key}.{name}[{k}]", source, nonneg=True) for k, x in enumerate(v)]
        else:
            out[str(name)] = None if v is None else _number(v, f"{key}.{name}", source, nonneg=True)
    return out


#: the keys of a ``ptz.pan`` / ``ptz.tilt`` block (any other key is refused: a misspelt ``continous`` must not be
#: dropped without a word)
UNIT_KEYS = ("scale_deg_per_unit", "offset_deg", "direction", "range", "standard_errors", "rms_deg", "continuous")


def _units(value, key: str, source: str) -> UnitMapping | None:
    """A ``ptz.pan`` / ``ptz.tilt`` block: its keys checked here, its values by :class:`UnitMapping` (the error names
    the file and ``key.<field>``)."""
    if value is None:
        return None
    d = _mapping(value, key, source)
    unknown = [k for k in d if k not in UNIT_KEYS]
    if unknown:
        raise InputError(f"unknown key {unknown[0]!r} (a device-unit block holds {', '.join(UNIT_KEYS)})",
                         source=source, key=f"{key}.{unknown[0]}")
    if d.get("continuous") is not None and key.endswith("tilt") and d["continuous"] is not False:
        raise InputError("only pan turns without end: a tilt axis cannot be continuous", source=source,
                         key=f"{key}.continuous")
    _require(d, ["scale_deg_per_unit"], key, source)
    try:
        return UnitMapping(scale_deg_per_unit=d["scale_deg_per_unit"], offset_deg=d.get("offset_deg", 0.0),
                           direction=d.get("direction", 1), range=d.get("range"), rms_deg=d.get("rms_deg"),
                           standard_errors=_errors_block(d.get("standard_errors"), f"{key}.standard_errors", source),
                           continuous=d.get("continuous", False))
    except InputError as exc:  # the dataclass validates each value once: name the file and the key
        raise InputError(exc.reason, source=source, key=f"{key}.{exc.key}" if exc.key else key) from None


def _zoom_step(value, key: str, source: str) -> ZoomStep:
    """A ``ptz.zoom`` step: its keys checked here, its values by :class:`ZoomStep` (the error names the file and
    ``key.<field>``)."""
    d = _mapping(value, key, source)
    _require(d, ["zoom", "fx", "fy", "ox", "oy"], key, source)
    model, coeffs = (None, None)
    if d.get("distortion") is not None:
        model, coeffs = _distortion(d["distortion"], f"{key}.distortion", source)
    extra = {k: v for k, v in d.items() if k not in _STEP_KEYS}
    if "standard_errors" in extra:
        extra["standard_errors"] = _errors_block(extra["standard_errors"], f"{key}.standard_errors", source)
    if extra.get("reprojection_rms_px") is not None:
        _number(extra["reprojection_rms_px"], f"{key}.reprojection_rms_px", source, nonneg=True)
    return _step(key, source, zoom=d["zoom"], fx=d["fx"], fy=d["fy"], ox=d["ox"], oy=d["oy"], skew=d.get("skew", 0.0),
                 distortion_model=model, distortion=coeffs, extra=extra)


def _step(key: str, source: str, **kw) -> ZoomStep:
    """``ZoomStep(**kw)``; its InputError (e.g. a focal length of 1e-300 px) names ``source`` and ``key.<field>``."""
    try:
        return ZoomStep(**kw)
    except InputError as exc:
        raise InputError(exc.reason, source=source, key=f"{key}.{exc.key}" if exc.key else key) from None


_MODEL_KEYS = ("ptzcal_model", "camera_name", "image_width", "image_height", "image_size", "intrinsics",
               "distortion", "ptz", "standard_errors", "reprojection_rms_px", "provenance", "mount")


def _ptzcal_model(data: dict, source: str) -> PTZModel:
    """A ptzcal model (or any mapping with an ``intrinsics`` block, e.g. ``decompose`` output), validated."""
    version = data.get("ptzcal_model", SCHEMA_VERSION)
    if isinstance(version, bool) or not isinstance(version, (int, float)) or version != SCHEMA_VERSION:
        raise InputError(f"unsupported schema version {version!r} (this ptzcal reads version {SCHEMA_VERSION})",
                         source=source, key="ptzcal_model")
    w, h = _image_size(data, source)
    name = data.get("camera_name", "camera")
    if not isinstance(name, str):
        raise InputError(f"must be a string, got {name!r}", source=source, key="camera_name")
    intr = None
    model, coeffs = _distortion(data.get("distortion"), "distortion", source)
    if data.get("intrinsics") is not None:
        block = _mapping(data["intrinsics"], "intrinsics", source)
        _require(block, ["fx", "fy", "ox", "oy"], "intrinsics", source)
        vals = {k: block.get(k, 0.0) for k in _INTRINSICS_FIELDS}
        try:  # Intrinsics checks the values (once); the error gets the file and the key in it
            intr = Intrinsics(image_width=w, image_height=h, distortion_model=model, distortion=coeffs, **vals)
        except InputError as exc:
            key = f"intrinsics.{exc.key}" if exc.key in _INTRINSICS_FIELDS else exc.key or "intrinsics"
            raise InputError(exc.reason, source=source, key=key) from None
    _check_agrees_with_intrinsics(data, intr, source)
    ptz = _mapping(data["ptz"], "ptz", source) if data.get("ptz") is not None else {}
    table = ptz.get("zoom")
    if table is None:
        table = []
    if not isinstance(table, list):
        raise InputError(f"must be a list of zoom steps, got {type(table).__name__}", source=source, key="ptz.zoom")
    steps = tuple(_zoom_step(v, f"ptz.zoom[{i}]", source) for i, v in enumerate(table))
    if intr is None and not steps:
        raise InputError("missing key (a model needs 'intrinsics' or a 'ptz.zoom' table)", source=source,
                         key="intrinsics")
    rms = data.get("reprojection_rms_px")
    prov = data.get("provenance")
    if prov is not None:
        _mapping(prov, "provenance", source)
    extra = {k: v for k, v in data.items() if k not in _MODEL_KEYS}
    try:
        return PTZModel(camera_name=name, image_width=w, image_height=h, intrinsics=intr,
                        pan_units=_units(ptz.get("pan"), "ptz.pan", source),
                        tilt_units=_units(ptz.get("tilt"), "ptz.tilt", source), zoom_table=steps,
                        standard_errors=_errors_block(data.get("standard_errors"), "standard_errors", source),
                        reprojection_rms_px=None if rms is None else _number(rms, "reprojection_rms_px", source,
                                                                              nonneg=True),
                        provenance=prov, extra=extra, source=source, mount=_mount(data, source))
    except InputError as exc:
        raise exc.with_source(source) from None


def model_from_mapping(data: dict, source: str) -> PTZModel:
    """A :class:`PTZModel` from a parsed mapping of any supported camera format (see the module doc)."""
    if "ptzcal_model" in data or "ptz" in data or ("intrinsics" in data and "camera_model" not in data):
        return _ptzcal_model(data, source)  # Kalibr's list of intrinsics goes with its camera_model
    found = _foreign_intrinsics(data, source)
    if found is None:
        raise InputError("no intrinsics found (expected a ptzcal model, an 'intrinsics' mapping, or a camera matrix "
                         f"as OpenCV, ROS and Kalibr write it: {', '.join(CAMERA_KEYS['camera_matrix'])})",
                         source=source)
    intr, block, prefix = found
    _, name = _spelling(block, "camera_name", source, prefix)
    name = "camera" if name is None else name
    if isinstance(name, bool) or not isinstance(name, (str, int)):  # ROS may write a numeric name unquoted
        raise InputError(f"must be a string, got {name!r:.40}", source=source, key=prefix + "camera_name")
    rms_key, rms = _spelling(block, "rms_px", source, prefix)
    return PTZModel(camera_name=str(name), image_width=intr.image_width, image_height=intr.image_height,
                    intrinsics=intr, source=source, mount=_mount(data, source),
                    reprojection_rms_px=None if rms is None else _number(rms, prefix + rms_key, source, nonneg=True))


def _mount(data: dict, source: str):
    """The ``mount`` block (ptzcal register), validated by :func:`ptzcal.io.mount_file.mount_from_mapping`."""
    return mount_from_mapping(data.get("mount"), source)


def load_model(path) -> PTZModel:
    """Read a :class:`PTZModel` from any supported camera file (or ``-``).

    >>> load_model("samples/ptz_model.yaml").pan_units.deg_from_device(0.5)  # doctest: +SKIP
    """
    source = source_name(path)
    return model_from_mapping(parse_mapping(read_text(path), source), source)


def load_intrinsics(path, zoom=None, extrapolate: bool = False) -> Intrinsics:
    """Read intrinsics from any supported camera file (or ``-``), at ``zoom`` for a PTZ model file.

    A zoom value outside the model's zoom table raises InputError unless ``extrapolate``.
    """
    return load_model(path).intrinsics_at(zoom, extrapolate=extrapolate)


# ---------------------------------------------------------------------------------------------------
# writers

def _as_model(model_or_intrinsics) -> PTZModel:
    if isinstance(model_or_intrinsics, PTZModel):
        return model_or_intrinsics
    if isinstance(model_or_intrinsics, Intrinsics):
        return model_from_intrinsics(model_or_intrinsics)
    raise TypeError(f"expected a PTZModel or Intrinsics, got {type(model_or_intrinsics).__name__}")


def _dist_block(model: str | None, coeffs) -> dict:
    coeffs = list(coeffs or ())
    return {"model": (model or "none") if coeffs else "none", "coefficients": coeffs}


def mapping_from_model(model_or_intrinsics, zoom=None, extrapolate: bool = False) -> dict:
    """The ptzcal schema mapping (docs/model-file.md) of a model; with ``zoom``, the camera at that zoom.

    With ``zoom`` the result holds the interpolated intrinsics, no zoom table, and ``zoom: Z``.
    """
    m = _as_model(model_or_intrinsics)
    intr = m.intrinsics_at(zoom, extrapolate=extrapolate) if zoom is not None else m.intrinsics
    out: dict = {"ptzcal_model": SCHEMA_VERSION, "camera_name": m.camera_name}
    if m.image_width is not None:
        out["image_width"] = m.image_width
    if m.image_height is not None:
        out["image_height"] = m.image_height
    if zoom is not None:
        out["zoom"] = float(zoom)
    if intr is not None:
        out["intrinsics"] = intr.as_dict()
        out["distortion"] = _dist_block(intr.distortion_model, intr.distortion)
    ptz: dict = {}
    if m.pan_units is not None:
        ptz["pan"] = m.pan_units.as_dict()
    if m.tilt_units is not None:
        ptz["tilt"] = m.tilt_units.as_dict()
    if m.zoom_table and zoom is None:
        steps = []
        for s in m.zoom_table:
            step = {"zoom": s.zoom, "fx": s.fx, "fy": s.fy, "ox": s.ox, "oy": s.oy, "skew": s.skew}
            if s.distortion is not None:
                step["distortion"] = _dist_block(s.distortion_model, s.distortion)
            step.update(s.extra)
            steps.append(step)
        ptz["zoom"] = steps
    if ptz:
        out["ptz"] = ptz
    if m.standard_errors and zoom is None:
        out["standard_errors"] = dict(m.standard_errors)
    if m.reprojection_rms_px is not None and zoom is None:
        out["reprojection_rms_px"] = m.reprojection_rms_px
    if m.provenance:
        out["provenance"] = dict(m.provenance)
    if m.mount is not None:
        _check_mount_head_errors(m)
        out["mount"] = mapping_from_mount(m.mount)
    out.update({k: v for k, v in m.extra.items() if k not in out and k != "zoom"})
    return to_builtin(out)


def _check_mount_head_errors(m: PTZModel) -> None:
    """A mount carrying head errors (Python, ``Mount.head_errors``) that the model's ``selfcal.head_errors`` does not
    hold would be dropped by the file (which keeps them in that block only): refused, naming the key."""
    if m.mount_head_errors_differ():
        raise InputError(f"the mount carries head errors {np.degrees(m.mount.head_errors).tolist()} deg that the "
                         "model's selfcal.head_errors does not hold: a model file keeps them there only (put them in "
                         "extra['selfcal']['head_errors'] in degrees)", source=m.source, key="selfcal.head_errors")


def dumps_ptzcal(model_or_intrinsics, zoom=None, extrapolate: bool = False, fmt: str = "yaml") -> str:
    """The ptzcal model file text (YAML, or JSON with ``fmt='json'``)."""
    return dumps(mapping_from_model(model_or_intrinsics, zoom, extrapolate), fmt)


def _camera_at(model_or_intrinsics, zoom, extrapolate) -> tuple[PTZModel, Intrinsics]:
    m = _as_model(model_or_intrinsics)
    if zoom is None and m.intrinsics is None and len(m.zoom_table) > 1:
        raise InputError("this format holds one camera and the model has a zoom table: give --zoom",
                         source=m.source)
    if m.mount is not None:  # not silently dropped: these formats have no place for it
        warnings.warn("the camera's mount (position and orientation in the world) is not written: OpenCV and ROS "
                      "camera files have no place for it (the ptzcal format keeps it)", PtzcalWarning, stacklevel=3)
    return m, m.intrinsics_at(zoom, extrapolate=extrapolate)


def _cv_float(v: float) -> str:
    # %.16e round-trips a double and is a float for both OpenCV and YAML 1.1 (PyYAML needs the dot)
    return f"{float(v):.16e}"


#: characters a FileStorage string cannot hold: control characters OpenCV does not unescape, and the line breaks
#: YAML folds inside a quoted string (NEL, LS, PS)
_CV_UNSAFE = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f\x85\u2028\u2029]")


def _cv_string(text: str, key: str, source: str | None) -> str:
    """``text`` as a FileStorage double-quoted string: backslash, quote, newline, tab and carriage return escaped (as
    cv2.FileStorage itself writes them, so that no value can end the string and start a key); a character
    FileStorage cannot hold is refused naming the key."""
    bad = _CV_UNSAFE.search(text)
    if bad:
        raise InputError(f"holds the character {bad.group()!r}, which an OpenCV FileStorage string cannot hold",
                         source=source, key=key)
    for raw, escaped in (("\\", "\\\\"), ('"', '\\"'), ("\n", "\\n"), ("\t", "\\t"), ("\r", "\\r")):
        text = text.replace(raw, escaped)
    return f'"{text}"'


def _cv_matrix(name: str, arr: np.ndarray) -> str:
    arr = np.atleast_2d(np.asarray(arr, dtype=np.float64))
    data = ", ".join(_cv_float(v) for v in arr.ravel())
    return (f"{name}: !!opencv-matrix\n   rows: {arr.shape[0]}\n   cols: {arr.shape[1]}\n   dt: d\n"
            f"   data: [ {data} ]\n")


def dumps_opencv(model_or_intrinsics, zoom=None, extrapolate: bool = False) -> str:
    """OpenCV FileStorage YAML: ``%YAML:1.0``, ``camera_matrix`` and ``distortion_coefficients``
    (``!!opencv-matrix``, row-major, N x 1 as OpenCV's calibration sample writes it), image size,
    ``camera_name``, ``avg_reprojection_error`` when known and ``zoom`` when evaluated at a zoom value.
    No distortion is written as five zeros (the same camera for OpenCV)."""
    m, intr = _camera_at(model_or_intrinsics, zoom, extrapolate)
    coeffs = np.asarray(intr.distortion if intr.distortion else (0.0,) * 5, dtype=np.float64).reshape(-1, 1)
    text = "%YAML:1.0\n---\n"
    if intr.image_width is not None:
        text += f"image_width: {intr.image_width}\nimage_height: {intr.image_height}\n"
    text += f"camera_name: {_cv_string(m.camera_name, 'camera_name', m.source)}\n"
    if zoom is not None:
        text += f"zoom: {_cv_float(zoom)}\n"
    text += _cv_matrix("camera_matrix", intr.K) + _cv_matrix("distortion_coefficients", coeffs)
    if m.reprojection_rms_px is not None and zoom is None:
        text += f"avg_reprojection_error: {_cv_float(m.reprojection_rms_px)}\n"
    return text


def dumps_ros(model_or_intrinsics, zoom=None, extrapolate: bool = False) -> str:
    """ROS camera_info YAML (camera_calibration_parsers key set) for one zoom step.

    ``rectification_matrix`` is the identity and ``projection_matrix`` is ``[K | 0]`` (a monocular
    camera). No distortion is written as ``plumb_bob`` with five zeros, as ROS drivers do.
    """
    m, intr = _camera_at(model_or_intrinsics, zoom, extrapolate)
    if intr.image_width is None:
        raise InputError("ROS camera_info needs the image size (image_width, image_height)", source=m.source,
                         key="image_width")
    coeffs = list(intr.distortion) if intr.distortion else [0.0] * 5
    model = intr.distortion_model if intr.distortion else "plumb_bob"
    # ROS: plumb_bob holds (k1, k2, p1, p2, k3), rational_polynomial (k1, k2, p1, p2, k3, k4, k5, k6).
    # OpenCV's 12/14-term models add thin-prism and tilt terms that camera_info cannot hold.
    if len(coeffs) == 4:
        coeffs.append(0.0)
    if len(coeffs) > 8:
        if any(coeffs[8:]):
            raise InputError(f"ROS camera_info cannot hold OpenCV's {len(coeffs)}-term distortion (thin-prism/tilt "
                             "terms beyond k6 are non-zero)", source=m.source, key="distortion.coefficients")
        coeffs = coeffs[:8]
    P = np.hstack([intr.K, np.zeros((3, 1))])
    out = {"image_width": intr.image_width, "image_height": intr.image_height, "camera_name": m.camera_name,
           "camera_matrix": {"rows": 3, "cols": 3, "data": intr.K.ravel().tolist()},
           "distortion_model": model,
           "distortion_coefficients": {"rows": 1, "cols": len(coeffs), "data": coeffs},
           "rectification_matrix": {"rows": 3, "cols": 3, "data": np.eye(3).ravel().tolist()},
           "projection_matrix": {"rows": 3, "cols": 4, "data": P.ravel().tolist()}}
    return dumps(out, "yaml")


def write_model(path, model: PTZModel) -> None:
    """Write ``model`` as a ptzcal model file, atomically."""
    write_text(path, dumps_ptzcal(model))


def provenance(command: str, inputs) -> dict:
    """A ``provenance`` block: command line, input files, UTC creation time, ptzcal version."""
    return {"command": command, "inputs": [str(i) for i in inputs],
            "created": datetime.now(timezone.utc).replace(microsecond=0).isoformat().replace("+00:00", "Z"),
            "ptzcal_version": __version__}


def _is_pan_result(data: dict) -> bool:
    """A ``ptzcal pan`` result: ``focal_px`` with the rotation fit's keys (it also holds its ``intrinsics``)."""
    if "focal_px" not in data:
        return False
    return ("intrinsics" not in data and "camera_matrix" not in data) or any(
        k in data for k in ("pan_deg", "images", "inliers", "focal_estimated"))


def _pan_result_step(data: dict, source: str, zoom: float, base: PTZModel) -> ZoomStep:
    """The zoom step of a pan result: fx = fy = focal_px; principal point: the result's estimated
    ``principal_point``, else the model's, else the result's camera, else the model's image centre; distortion: the
    result camera's (the focal length was fitted through it), else the model's. The image size the result states
    (``image_width`` / ``image_height``) must be the model's; its standard errors of focal_px (and of the principal
    point when estimated) become the step's, and ``rms_px`` its ``reprojection_rms_px``."""
    f = _number(data["focal_px"], "focal_px", source, positive=True)
    cam = _pan_camera(data, source, base)
    pp = data.get("principal_point")
    if pp is not None:
        if not isinstance(pp, list) or len(pp) != 2:
            raise InputError(f"must be [u, v], got {pp!r}", source=source, key="principal_point")
        ox, oy = (_number(v, f"principal_point[{i}]", source) for i, v in enumerate(pp))
    elif base.intrinsics is not None:
        ox, oy = base.intrinsics.ox, base.intrinsics.oy
    elif cam is not None:
        ox, oy = cam.ox, cam.oy
    elif base.image_width is not None and base.image_height is not None:
        ox, oy = (base.image_width - 1) / 2.0, (base.image_height - 1) / 2.0
    else:
        raise InputError("the pan result has no principal_point and the model no image size", source=source)
    extra = {"standard_errors": _pan_errors(data, source, pp is not None)}
    if not extra["standard_errors"]:
        del extra["standard_errors"]
    if data.get("rms_px") is not None:
        extra["reprojection_rms_px"] = _number(data["rms_px"], "rms_px", source, nonneg=True)
    extra["provenance"] = {"from": source, "kind": "pan result"}
    dist = cam.distortion if cam is not None and cam.distortion else None
    return _step("focal_px", source, zoom=zoom, fx=f, fy=f, ox=ox, oy=oy, extra=extra,
                 distortion_model=cam.distortion_model if dist else None, distortion=dist)


def _pan_camera(data: dict, source: str, base: PTZModel) -> Intrinsics | None:
    """The camera a pan result states (its ``intrinsics``, image size, distortion), checked against the model's
    image size: a result for other images is refused naming both sizes."""
    w, h = _image_size(data, source)
    cam = None
    if isinstance(data.get("intrinsics"), dict):
        block = data["intrinsics"]
        _require(block, ["fx", "fy", "ox", "oy"], "intrinsics", source)
        vals = {k: _number(block.get(k, 0.0), f"intrinsics.{k}", source) for k in ("fx", "fy", "ox", "oy", "skew")}
        model, coeffs = _distortion(data.get("distortion"), "distortion", source)
        try:
            cam = Intrinsics(image_width=w, image_height=h, distortion_model=model, distortion=coeffs, **vals)
        except InputError as exc:
            raise InputError(exc.reason, source=source, key=exc.key or "intrinsics") from None
    if w is not None and base.image_width is not None and (w, h) != (base.image_width, base.image_height):
        raise InputError(f"the pan result is for {w}x{h} images, the model {base.source or ''} for "
                         f"{base.image_width}x{base.image_height}: add it to a model of its image size",
                         source=source, key="image_width")
    if cam is not None and base.image_width is not None and not (
            0 <= cam.ox <= base.image_width and 0 <= cam.oy <= base.image_height):
        raise InputError(f"the pan result's principal point ({cam.ox:g}, {cam.oy:g}) is outside the model's "
                         f"{base.image_width}x{base.image_height} image: a result for other images?", source=source,
                         key="intrinsics")
    return cam


def _pan_errors(data: dict, source: str, center: bool) -> dict:
    """The step's standard errors from a pan result: focal_px (as fx, fy) and, when the result estimated the
    principal point, ox and oy; the result's pan/tilt/roll errors belong to its angles, not to the camera."""
    ses = data.get("standard_errors")
    ses = {} if ses is None else _mapping(ses, "standard_errors", source)
    out = {}
    if ses.get("focal_px") is not None:
        out["fx"] = out["fy"] = _number(ses["focal_px"], "standard_errors.focal_px", source, nonneg=True)
    for k in ("ox", "oy") if center else ():
        if ses.get(k) is not None:
            out[k] = _number(ses[k], f"standard_errors.{k}", source, nonneg=True)
    return out


def zoom_step_from_result(data: dict, source: str, zoom: float, base: PTZModel) -> ZoomStep:
    """The zoom step at ``zoom`` from a parsed result: a calibrate/decompose output or any camera file mapping, or a
    pan result (:func:`_pan_result_step`). The result's image size must be the model's. Standard errors,
    reprojection RMS and the source are kept in the step's ``extra``. InputError names the key."""
    if _is_pan_result(data):
        return _pan_result_step(data, source, zoom, base)
    other = model_from_mapping(data, source)
    intr = other.intrinsics_at(None)
    if base.image_width is not None and intr.image_width is not None and \
            (intr.image_width, intr.image_height) != (base.image_width, base.image_height):
        raise InputError(f"is for {intr.image_width}x{intr.image_height} images, the model for "
                         f"{base.image_width}x{base.image_height}", source=source, key="image_width")
    extra = {"provenance": {"from": source}}
    if other.standard_errors:
        extra["standard_errors"] = _errors_block(other.standard_errors, "standard_errors", source)
    if other.reprojection_rms_px is not None:
        extra["reprojection_rms_px"] = float(np.float64(other.reprojection_rms_px))
    # the result's distortion, also an explicit "none" (a calibration without distortion); a result that says nothing
    # about distortion (decompose output) takes the model's
    explicit = any(data.get(k) is not None for k in ("distortion", *CAMERA_KEYS["distortion"]))
    dist = intr.distortion if intr.distortion or explicit else None
    return _step("intrinsics", source, zoom=zoom, fx=intr.fx, fy=intr.fy, ox=intr.ox, oy=intr.oy, skew=intr.skew,
                 distortion_model=intr.distortion_model if dist is not None else None, distortion=dist, extra=extra)


def angle_from_result(data: dict, key: str, source: str) -> float:
    """The angle ``data[key]`` (e.g. ``pan_deg`` of a pan result) as a finite float of at most
    :data:`MAX_ANGLE_DEG` in magnitude; InputError naming the key."""
    if key not in data:
        raise InputError("missing key", source=source, key=key)
    angle = _number(data[key], key, source)
    if abs(angle) > MAX_ANGLE_DEG:
        raise InputError(f"must be at most {MAX_ANGLE_DEG:g} degrees in magnitude, got {angle!r}", source=source,
                         key=key)
    return angle


#: an angle read from a result file beyond this (degrees) is a broken file (a head turns a few times at most)
