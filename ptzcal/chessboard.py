"""Planar-target (Zhang) calibration: chessboard corners in images, or corner files, into intrinsics.

Corner detection: ``cv2.findChessboardCorners`` with sub-pixel refinement ``cv2.cornerSubPix``
(11 x 11 window, as OpenCV's calibration sample) or ``cv2.findChessboardCornersSB`` (``detector="sb"``).
Calibration: ``cv2.calibrateCameraExtended`` (Zhang's closed form, then Levenberg-Marquardt on the
reprojection error), which also returns the standard deviations of the intrinsics and the RMS
reprojection error per view. OpenCV's model has zero skew.

Distortion models (``dist_model``), OpenCV coefficient order (k1, k2, p1, p2, k3, k4, k5, k6):

- ``k1k2p1p2k3`` (default, as OpenCV), ``k1k2p1p2``, ``k1k2`` (two radial terms, as Zhang), ``k1``,
  ``none``, ``rational`` (8 coefficients).

Example
-------
>>> parse_length("25mm"), parse_board("9x6")
(0.025, (9, 6))
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from .errors import DegenerateDataError, EstimationError, InputError
from .geometry.camera import Intrinsics, distortion_model_for
from .geometry.validate import as_choice, as_float_array, as_image_size

_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "": 1.0}
#: square sizes accepted by :func:`parse_length` (metres), inner corners per side by :func:`parse_board`
SQUARE_LIMITS_M = (1e-9, 1e6)
MAX_BOARD_CORNERS = 1000

#: dist_model -> (calibrateCamera flags as names, coefficients kept)
DIST_MODELS = {
    "k1k2p1p2k3": ((), 5),
    "k1k2p1p2": (("CALIB_FIX_K3",), 4),
    "k1k2": (("CALIB_FIX_K3", "CALIB_ZERO_TANGENT_DIST"), 2),
    "k1": (("CALIB_FIX_K2", "CALIB_FIX_K3", "CALIB_ZERO_TANGENT_DIST"), 1),
    "none": (("CALIB_FIX_K1", "CALIB_FIX_K2", "CALIB_FIX_K3", "CALIB_ZERO_TANGENT_DIST"), 0),
    "rational": (("CALIB_RATIONAL_MODEL",), 8),
}
_STD_NAMES = ("fx", "fy", "ox", "oy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")


def parse_length(text: str) -> float:
    """A length in metres from ``25mm``, ``2.5cm``, ``0.025m`` or a plain number (metres)."""
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(mm|cm|m)?\s*", str(text))
    if not m:
        raise InputError(f"square size must be a number with an optional unit mm, cm or m, got {text!r:.40}")
    value = float(m.group(1)) * _UNITS[m.group(2) or ""]
    if value <= 0:
        raise InputError(f"square size must be > 0, got {text!r}")
    if not SQUARE_LIMITS_M[0] <= value <= SQUARE_LIMITS_M[1]:  # 1e400 is inf, 1e-320mm a subnormal
        raise InputError(f"square size must be between {SQUARE_LIMITS_M[0]:g} and {SQUARE_LIMITS_M[1]:g} m, "
                         f"got {text!r:.40}")
    return value


def parse_board(text: str) -> tuple[int, int]:
    """Inner corners ``COLSxROWS`` (e.g. ``9x6``) -> (cols, rows)."""
    m = re.fullmatch(r"\s*([0-9]{1,9})\s*[xX]\s*([0-9]{1,9})\s*", str(text))
    if not m or not all(2 <= int(g) <= MAX_BOARD_CORNERS for g in m.groups()):
        raise InputError(f"chessboard must be inner corners as COLSxROWS with both >= 2 (and at most "
                         f"{MAX_BOARD_CORNERS}), e.g. 9x6, got {text!r:.40}")
    return int(m.group(1)), int(m.group(2))


def board_points(cols: int, rows: int, square: float) -> np.ndarray:
    """Model corners (cols*rows, 3) on Z = 0, row by row, in the order OpenCV's detectors return them.

    ``square`` is the side of one square (any length unit; the intrinsics do not depend on it).

    >>> board_points(3, 2, 0.025)[[0, 1, 3]].tolist()
    [[0.0, 0.0, 0.0], [0.025, 0.0, 0.0], [0.0, 0.025, 0.0]]
    """
    if int(cols) != cols or int(rows) != rows or cols < 2 or rows < 2:
        raise InputError(f"a chessboard needs at least 2x2 inner corners, got {cols}x{rows}")
    if not (np.isfinite(square) and square > 0):
        raise InputError(f"square size must be a positive number, got {square!r}")
    grid = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * float(square)
    return np.hstack([grid, np.zeros((grid.shape[0], 1))])


def detect_corners(gray: np.ndarray, board: tuple[int, int], detector: str = "classic") -> np.ndarray | None:
    """Chessboard inner corners (N, 2) in pixels of a gray uint8 image (H, W), or None when not found.

    ``board`` is (cols, rows) of inner corners, as :func:`parse_board` returns it. The corners come in
    OpenCV's order (row by row), matching :func:`board_points`.
    """
    import cv2

    gray = np.asarray(gray)
    if gray.ndim != 2 or gray.dtype != np.uint8 or gray.size == 0:
        raise InputError(f"corner detection needs a gray uint8 image (H, W), got {gray.dtype} {gray.shape}")
    try:
        ok = isinstance(board, (tuple, list)) and len(board) == 2 and all(
            isinstance(b, (int, np.integer)) and not isinstance(b, bool) and 2 <= b <= 1000 for b in board)
    except TypeError:
        ok = False
    if not ok:
        raise InputError(f"board must be (cols, rows) of inner corners, integers 2..1000, got {board!r}")
    board = (int(board[0]), int(board[1]))

    try:
        return _find_corners(gray, board, detector)
    except cv2.error:  # e.g. an image a few pixels wide: OpenCV's thresholds assert on its size
        if min(gray.shape) >= 64:
            raise EstimationError(f"OpenCV corner detection failed on a {gray.shape[1]}x{gray.shape[0]} "
                                  "image") from None
        return None


def _find_corners(gray: np.ndarray, board: tuple[int, int], detector: str) -> np.ndarray | None:
    import cv2

    if detector == "sb":
        ok, corners = cv2.findChessboardCornersSB(gray, board, cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_EXHAUSTIVE
                                                  | cv2.CALIB_CB_ACCURACY)
        return corners.reshape(-1, 2).astype(np.float64) if ok else None
    if detector != "classic":
        raise InputError(f"detector must be 'classic' or 'sb', got {detector!r}")
    ok, corners = cv2.findChessboardCorners(gray, board, cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not ok:
        return None
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 30, 1e-4)
    corners = cv2.cornerSubPix(gray, corners, (11, 11), (-1, -1), crit)
    return corners.reshape(-1, 2).astype(np.float64)


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate`: intrinsics (with distortion), standard errors (pixels, and unitless
    for distortion), overall and per-view RMS reprojection error (pixels)."""

    intrinsics: Intrinsics
    standard_errors: dict
    rms_px: float
    per_view_rms_px: np.ndarray
    views: int
    points: int
    dist_model: str
    rotation_vectors: np.ndarray = field(repr=False, default=None)
    translations: np.ndarray = field(repr=False, default=None)


def calibrate(object_points, image_points, image_size: tuple[int, int], dist_model: str = "k1k2p1p2k3",
              fix_aspect: bool = False, fix_principal_point: bool = False) -> Calibration:
    """Intrinsics from V >= 2 views of a planar target (list of (N_v, 3) model and (N_v, 2) image points).

    ``image_size`` is (width, height). Standard errors come from OpenCV's ``stdDeviationsIntrinsics``
    (the LM covariance scaled by the residual variance).

    Example: ``calibrate([board_points(9, 6, 0.025)] * n, corners_per_view, (640, 480), "k1k2")``.
    """
    import cv2

    w, h = as_image_size(image_size)

    as_choice(dist_model, tuple(DIST_MODELS), "distortion model")
    for what, v in (("model points", object_points), ("image points", image_points)):
        try:
            ok = not isinstance(v, (str, bytes, dict)) and len(v) >= 0
        except TypeError:
            ok = False
        if not ok:
            raise InputError(f"{what} must be a list of per-view arrays, got {type(v).__name__}")
    if len(object_points) != len(image_points):
        raise InputError(f"need one model-point set per view, got {len(object_points)} and {len(image_points)}")
    if len(image_points) < 2:
        raise DegenerateDataError(f"planar calibration needs at least 2 views of the target, got {len(image_points)}")
    obj, img = [], []
    for v, (o, i) in enumerate(zip(object_points, image_points, strict=True)):
        o, i = as_float_array(o, f"view {v} model points"), as_float_array(i, f"view {v} image points")
        if o.ndim != 2 or o.shape[1] != 3 or i.shape != (o.shape[0], 2) or o.shape[0] < 4:
            raise InputError(f"view {v}: model points must be (N, 3) and image points (N, 2) with N >= 4, "
                             f"got {o.shape} and {i.shape}")
        if not (np.all(np.isfinite(o)) and np.all(np.isfinite(i))):
            raise InputError(f"view {v}: points must be finite")
        if np.abs(o).max() > 1e30 or np.abs(i).max() > 1e9:  # OpenCV works in float32
            raise InputError(f"view {v}: model points must be within 1e30 and image points within 1e9 px, got "
                             f"{np.abs(o).max():g} and {np.abs(i).max():g}")
        obj.append(o.astype(np.float32))
        img.append(i.astype(np.float32).reshape(-1, 1, 2))
    names, ncoef = DIST_MODELS[dist_model]
    flags = 0
    for n in names:
        flags |= getattr(cv2, n)
    if fix_aspect:
        flags |= cv2.CALIB_FIX_ASPECT_RATIO
    if fix_principal_point:
        flags |= cv2.CALIB_FIX_PRINCIPAL_POINT
    K0 = np.array([[1.0, 0, (w - 1) / 2], [0, 1.0, (h - 1) / 2], [0, 0, 1]])
    try:
        rms, K, dist, rvecs, tvecs, std_in, _std_ex, per_view = cv2.calibrateCameraExtended(
            obj, img, (w, h), K0, None, flags=flags)
    except cv2.error as exc:
        raise EstimationError(f"OpenCV calibration failed: {str(exc).strip().splitlines()[-1]}") from None
    dist = np.asarray(dist, dtype=np.float64).ravel()
    std = np.asarray(std_in, dtype=np.float64).ravel()
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(dist)) and np.isfinite(rms)):
        raise EstimationError("OpenCV calibration returned non-finite values (too few or degenerate views?)")
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise EstimationError(f"OpenCV calibration returned focal lengths fx={K[0, 0]:.4g}, fy={K[1, 1]:.4g} px (not "
                              "positive): the views do not determine the camera (degenerate or inconsistent corners)")
    if not np.all(np.isfinite(std[: 4 + ncoef])):
        raise EstimationError("OpenCV calibration returned non-finite standard errors: the views do not determine "
                              "the intrinsics (add views at different angles)")
    # OpenCV's order: fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6, ...; only the estimated terms are kept
    ses = {n: float(std[i]) for i, n in enumerate(_STD_NAMES[: 4 + ncoef]) if i < std.size}
    if fix_aspect:  # fx = a * fy with a fixed: fx's error follows fy's
        ses["fx"] = ses["fy"] * K[0, 0] / K[1, 1]
    # the coefficients the model estimates; k1 / k1k2 are written as plumb_bob with zeros (the same camera)
    coeffs = () if ncoef == 0 else tuple(dist[:ncoef]) + (0.0,) * (5 - ncoef if ncoef < 4 else 0)
    model = distortion_model_for(len(coeffs))
    intr = Intrinsics.from_K(K, image_width=w, image_height=h, distortion_model=model, distortion=coeffs)
    return Calibration(intrinsics=intr, standard_errors=ses, rms_px=float(rms),
                       per_view_rms_px=np.asarray(per_view, dtype=np.float64).ravel(), views=len(img),
                       points=int(sum(o.shape[0] for o in obj)), dist_model=dist_model,
                       rotation_vectors=np.asarray(rvecs, dtype=np.float64).reshape(-1, 3),
                       translations=np.asarray(tvecs, dtype=np.float64).reshape(-1, 3))


def corners_from_rows(table: np.ndarray, dims: int = 2) -> np.ndarray:
    """Points from a numeric table whose rows hold k points of ``dims`` numbers each (Zhang's files:
    8 numbers per row = 4 corners (x, y) of one square) -> (N, dims), in file order."""
    table = np.asarray(table, dtype=np.float64)
    if table.ndim != 2 or table.shape[1] == 0:
        raise InputError(f"a corner table must have shape (rows, k * {dims}), got {table.shape}")
    if table.shape[1] % dims:
        raise InputError(f"rows must hold a multiple of {dims} numbers (points of {dims} coordinates), "
                         f"got {table.shape[1]}")
    bad = ~np.isfinite(table)
    if bad.any():
        row = int(np.argwhere(bad)[0][0])
        raise InputError(f"row {row} (0-based data row) holds a non-finite value ({table[row][bad[row]][0]})")
    return table.reshape(-1, dims)
