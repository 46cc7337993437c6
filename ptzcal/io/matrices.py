"""Reading a 3x4 camera matrix (the input of ``ptzcal decompose``).

Accepted (detected from the content, not the file name; ``-`` reads standard input):

- a YAML/JSON mapping with ``camera_matrix`` (3 lists of 4 numbers, e.g. the output of ``ptzcal estimate``),
  or ``projection_matrix`` (a ROS camera_info file); either may also be a ``{rows, cols, data}`` mapping or an
  OpenCV ``!!opencv-matrix``. Optional ``points_centroid`` [X, Y, Z] (written by ``estimate``: a point in
  front of the camera) and ``world`` (rows X, Y, Z) are returned as points that fix the sign of the matrix;
  optional ``camera_matrix_covariance`` (12 x 12, the entries of the matrix row-major, as ``estimate`` writes)
  is returned for ``decompose`` to propagate;
- a text file of 3 rows of 4 numbers (whitespace or commas, ``#`` comments, an optional header line), such as
  the Oxford VGG ``*.P`` files.

Example
-------
>>> cam = parse_camera_matrix("camera_matrix: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 2]]\\n", "m.yaml")
>>> cam.matrix.shape, cam.points is None
((3, 4), True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .camera_files import matrix_from_value
from .text import get_array, looks_structured, parse_mapping, parse_table, read_table, read_text, source_name

#: keys holding the 3x4 matrix, in the order they are looked for
MATRIX_KEYS = ("camera_matrix", "projection_matrix")
#: the key of the covariance (12 x 12) of camera_matrix's entries (row-major), as ``ptzcal estimate`` writes it
COVARIANCE_KEY = "camera_matrix_covariance"


@dataclass(frozen=True)
class CameraMatrixFile:
    """A camera matrix as read from ``source``: ``matrix`` (3, 4) and optional ``points`` (K, 3) in front of it.

    ``points_from`` names the key the points came from (``points_centroid`` or ``world``), or None.
    ``covariance`` (12, 12): ``camera_matrix_covariance`` of the entries of ``matrix`` (row-major), or None;
    ``unpropagated``: uncertainty keys present without it (``standard_errors`` of an older estimate output).
    """

    matrix: np.ndarray
    source: str
    points: np.ndarray | None = None
    points_from: str | None = None
    covariance: np.ndarray | None = None
    unpropagated: tuple[str, ...] = ()


def parse_camera_matrix(text: str, source: str) -> CameraMatrixFile:
    """Parse a camera matrix from ``text`` (YAML/JSON mapping or 3 rows of 4 numbers); InputError naming ``source``."""
    if not looks_structured(text):
        table = parse_table(text, 4, source)
        if table.shape[0] != 3:
            raise InputError(f"expected 3 rows of 4 numbers (a 3x4 camera matrix), got {table.shape[0]} rows",
                             source=source)
        if not np.all(np.isfinite(table)):
            raise InputError("the camera matrix holds a non-finite value", source=source)
        return CameraMatrixFile(matrix=table, source=source)
    data = parse_mapping(text, source)
    present = [k for k in MATRIX_KEYS if k in data]
    if not present:
        raise InputError(f"missing key (expected {' or '.join(MATRIX_KEYS)}: a 3x4 camera matrix)",
                         source=source, key=MATRIX_KEYS[0])
    first_error = None
    for key in present:  # a ROS file's camera_matrix is K (3x3); its projection_matrix is the 3x4 one
        try:
            matrix = _matrix_value(data, key, source)
            break
        except InputError as exc:
            first_error = first_error or exc
    else:
        raise first_error
    points, points_from = None, None
    if data.get("points_centroid") is not None:
        points, points_from = get_array(data, "points_centroid", (3,), source).reshape(1, 3), "points_centroid"
    elif data.get("world") is not None:
        points, points_from = get_array(data, "world", (-1, 3), source), "world"
    covariance, unpropagated = None, ()
    if data.get(COVARIANCE_KEY) is not None:
        if key != MATRIX_KEYS[0]:
            raise InputError(f"{COVARIANCE_KEY} is the covariance of camera_matrix, but the matrix was read from {key}",
                             source=source, key=COVARIANCE_KEY)
        covariance = get_array(data, COVARIANCE_KEY, (12, 12), source)
    elif data.get("standard_errors") is not None:
        unpropagated = ("standard_errors",)
    return CameraMatrixFile(matrix=matrix, source=source, points=points, points_from=points_from,
                            covariance=covariance, unpropagated=unpropagated)


def _matrix_value(data: dict, key: str, source: str) -> np.ndarray:
    value = data[key]
    if isinstance(value, (dict, np.ndarray)):  # {rows, cols, data} or an OpenCV matrix
        matrix = matrix_from_value(value, key, source)
        if matrix.shape != (3, 4):
            raise InputError(f"must have shape (3, 4), got {matrix.shape}", source=source, key=key)
        return matrix
    return get_array(data, key, (3, 4), source)


def read_camera_matrix(path) -> CameraMatrixFile:
    """Read a camera matrix from ``path`` (``-`` for standard input); see :func:`parse_camera_matrix`."""
    return parse_camera_matrix(read_text(path), source_name(path))


def read_world_points(path) -> np.ndarray:
    """World points (K, 3) from a table of rows ``X Y Z`` or ``X Y Z u v`` (the pixels are ignored)."""
    points = read_table(path, (3, 5))[:, :3]
    bad = ~np.isfinite(points)
    if bad.any():
        row = int(np.argwhere(bad)[0][0])
        raise InputError(f"point {row} (0-based data row) holds a non-finite value", source=source_name(path))
    return points
