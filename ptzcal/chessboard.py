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
from .geometry.limits import MAX_PIXEL_PX
from .geometry.validate import as_choice, as_float_array, as_image_size
from .io.images import read_image
from .io.text import read_table

# OpenCV, and the model (which imports the world geometry and OpenCV), are imported in the functions that use
# them: ``ptzcal calibrate --help`` reads DIST_MODELS from here and starts without loading OpenCV or SciPy
# (tests/cli/test_cli_startup.py)

_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
#: square sizes accepted by :func:`parse_length` (metres), inner corners per side by :func:`parse_board`
SQUARE_LIMITS_M = (1e-9, 1e6)
MAX_BOARD_CORNERS = 1000
#: OpenCV calibrates in float32: model points (target units) and image points (px) beyond these are refused
MAX_MODEL_POINT = 1e30
MAX_PIXEL = MAX_PIXEL_PX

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
    """A length in metres from ``25mm``, ``2.5cm`` or ``0.025m``.

    A number without a unit is refused: ``25`` could be millimetres (the usual size of a printed square)
    or metres, and the extrinsics would be 1000 times off.
    """
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(mm|cm|m)?\s*", str(text))
    if not m:
        raise InputError(f"square size must be a number with a unit mm, cm or m (e.g. 25mm), got {text!r:.40}")
    if not m.group(2):
        raise InputError(f"square size must be given with its unit: {text.strip()!r} has no unit; give "
                         f"{m.group(1)}mm, {m.group(1)}cm or {m.group(1)}m (the unit of the extrinsics; the intrinsics "
                         "do not depend on it)")
    value = float(m.group(1)) * _UNITS[m.group(2)]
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
    as_choice(dist_model, tuple(DIST_MODELS), "dist_model")
    obj, img = _opencv_views(object_points, image_points)
    K0 = np.array([[1.0, 0, (w - 1) / 2], [0, 1.0, (h - 1) / 2], [0, 0, 1]])
    try:
        rms, K, dist, rvecs, tvecs, std_in, _std_ex, per_view = cv2.calibrateCameraExtended(
            obj, img, (w, h), K0, None, flags=_opencv_flags(dist_model, fix_aspect, fix_principal_point))
    except cv2.error as exc:
        raise EstimationError(f"OpenCV calibration failed: {str(exc).strip().splitlines()[-1]}") from None
    dist = np.asarray(dist, dtype=np.float64).ravel()
    std = np.asarray(std_in, dtype=np.float64).ravel()
    ncoef = DIST_MODELS[dist_model][1]
    _check_opencv_result(K, dist, rms, std[: 4 + ncoef])
    # OpenCV's order: fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6, ...; only the estimated terms are kept
    ses = {n: float(std[i]) for i, n in enumerate(_STD_NAMES[: 4 + ncoef]) if i < std.size}
    if fix_aspect:  # fx = a * fy with a fixed: fx's error follows fy's
        ses["fx"] = ses["fy"] * K[0, 0] / K[1, 1]
    # the coefficients the model estimates; k1 / k1k2 are written as plumb_bob with zeros (the same camera)
    coeffs = () if ncoef == 0 else tuple(dist[:ncoef]) + (0.0,) * (5 - ncoef if ncoef < 4 else 0)
    intr = Intrinsics.from_K(K, image_width=w, image_height=h, distortion_model=distortion_model_for(len(coeffs)),
                             distortion=coeffs)
    return Calibration(intrinsics=intr, standard_errors=ses, rms_px=float(rms),
                       per_view_rms_px=np.asarray(per_view, dtype=np.float64).ravel(), views=len(img),
                       points=int(sum(o.shape[0] for o in obj)), dist_model=dist_model,
                       rotation_vectors=np.asarray(rvecs, dtype=np.float64).reshape(-1, 3),
                       translations=np.asarray(tvecs, dtype=np.float64).reshape(-1, 3))


def _opencv_views(object_points, image_points) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The views as OpenCV's float32 arrays, each checked: (N, 3) model and (N, 2) image points, N >= 4,
    finite, within float32's reach."""
    for what, v in (("object_points", object_points), ("image_points", image_points)):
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
        if np.abs(o).max() > MAX_MODEL_POINT or np.abs(i).max() > MAX_PIXEL:  # OpenCV works in float32
            raise InputError(f"view {v}: model points must be within {MAX_MODEL_POINT:g} and image points within "
                             f"{MAX_PIXEL:g} px, got {np.abs(o).max():g} and {np.abs(i).max():g}")
        obj.append(o.astype(np.float32))
        img.append(i.astype(np.float32).reshape(-1, 1, 2))
    return obj, img


def _opencv_flags(dist_model: str, fix_aspect: bool, fix_principal_point: bool) -> int:
    import cv2

    flags = 0
    for name in DIST_MODELS[dist_model][0]:
        flags |= getattr(cv2, name)
    if fix_aspect:
        flags |= cv2.CALIB_FIX_ASPECT_RATIO
    if fix_principal_point:
        flags |= cv2.CALIB_FIX_PRINCIPAL_POINT
    return flags


def _check_opencv_result(K, dist, rms, std) -> None:
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(dist)) and np.isfinite(rms)):
        raise EstimationError("OpenCV calibration returned non-finite values (too few or degenerate views?)")
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise EstimationError(f"OpenCV calibration returned focal lengths fx={K[0, 0]:.4g}, fy={K[1, 1]:.4g} px (not "
                              "positive): the views do not determine the camera (degenerate or inconsistent corners)")
    if not np.all(np.isfinite(std)):
        raise EstimationError("OpenCV calibration returned non-finite standard errors: the views do not determine "
                              "the intrinsics (add views at different angles)")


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


# --------------------------------------------------------------------------------------------------
# the pipeline: image files (or corner files) -> views -> calibration -> model
# --------------------------------------------------------------------------------------------------

@dataclass
class BoardViews:
    """Views of a planar target ready for :func:`calibrate`: the source of each view (image or corner file),
    its model points (N, 3) and pixels (N, 2), the image size, the images whose board was not found, and
    what the calibration block of the output records (``info``)."""

    names: list[str]
    object_points: list[np.ndarray]
    image_points: list[np.ndarray]
    image_size: tuple[int, int] | None
    not_found: list[str] = field(default_factory=list)
    info: dict = field(default_factory=dict)
    board: tuple[int, int] | None = None


@dataclass
class BoardCalibration:
    """Result of :func:`calibrate_images` / :func:`calibrate_corner_files`: the views and the calibration."""

    views: BoardViews
    calibration: Calibration

    def calibration_block(self) -> dict:
        """The ``calibration`` block of the output: the inputs' description, views, points, per-image RMS."""
        cal = self.calibration
        return {**self.views.info, "views": cal.views, "points": cal.points,
                "per_image": [{"file": n, "rms_px": float(r)} for n, r in zip(self.views.names, cal.per_view_rms_px,
                                                                               strict=True)]}

    def reprojected(self, view: int) -> np.ndarray:
        """The calibrated camera's projection (N, 2) px of view ``view``'s model points."""
        import cv2

        cal, intr = self.calibration, self.calibration.intrinsics
        dist = np.asarray(intr.distortion, dtype=np.float64)
        proj, _ = cv2.projectPoints(self.views.object_points[view], cal.rotation_vectors[view],
                                    cal.translations[view], intr.K, dist if dist.size else None)
        return proj.reshape(-1, 2)

    def drawings(self):
        """Yield ``(image file, picture)`` for every image whose board was found: the detected corners with the
        reprojection errors (x20) and a caption (its RMS and worst error). Each image is read again when its
        picture is made (no image is kept in memory); :func:`draw_not_found` draws the others."""
        from .drawing import draw_corners  # (drawing imports OpenCV at its top: not at calibrate --help)

        for k, f in enumerate(self.views.names):
            c, proj = self.views.image_points[k], self.reprojected(k)
            err = np.linalg.norm(proj - c, axis=1)
            caption = (f"{_basename(f)}: {len(c)} corners, RMS {self.calibration.per_view_rms_px[k]:.2f} px, "
                       f"worst {err.max():.2f} px (magenta: error x20)")
            yield f, draw_corners(read_image(f), self.views.board, c, proj, caption)

    def as_model(self, camera_name: str = "camera", zoom: float | None = None, provenance: dict | None = None):
        """A new :class:`ptzcal.model.PTZModel` holding the intrinsics (and, with ``zoom``, one zoom step)."""
        from .model import model_from_intrinsics

        cal = self.calibration
        steps = () if zoom is None else (self.zoom_step(zoom, provenance),)
        return model_from_intrinsics(cal.intrinsics, camera_name=camera_name, zoom_table=steps,
                                     standard_errors=cal.standard_errors, reprojection_rms_px=cal.rms_px,
                                     provenance=provenance, extra={"calibration": self.calibration_block()})

    def zoom_step(self, zoom: float, provenance: dict | None = None):
        """The calibration as a :class:`ptzcal.model.ZoomStep` at ``zoom``."""
        from .model import ZoomStep

        cal = self.calibration
        return ZoomStep.from_intrinsics(zoom, cal.intrinsics, extra={
            "standard_errors": cal.standard_errors, "reprojection_rms_px": cal.rms_px,
            "calibration": self.calibration_block(), "provenance": provenance})

    def add_to(self, model, zoom: float, replace_existing: bool = False, provenance: dict | None = None):
        """``model`` with this calibration as its zoom step ``zoom``; InputError when the model is for another
        image size (naming both), or already has that step and not ``replace_existing``."""
        size = self.calibration.intrinsics.image_width, self.calibration.intrinsics.image_height
        if model.image_width is not None and (model.image_width, model.image_height) != size:
            raise InputError(f"the model is for {model.image_width}x{model.image_height} images, these are "
                             f"{size[0]}x{size[1]}", source=model.source, key="image_width")
        return model.with_zoom_step(self.zoom_step(zoom, provenance), replace_existing=replace_existing)


def draw_not_found(gray: np.ndarray, board: tuple[int, int], image_file) -> np.ndarray:
    """The picture of an image whose board was not found: the image with a red "board not found" caption."""
    from .drawing import draw_corners

    return draw_corners(gray, board, None, caption=_basename(image_file))


def _basename(path) -> str:
    return str(path).replace("\\", "/").rsplit("/", 1)[-1]


def detect_boards(image_files, board: tuple[int, int], square_m: float | None = None, detector: str = "classic",
                  on_image=None) -> BoardViews:
    """Find the chessboard in each image file (one at a time, in order).

    ``board`` (cols, rows) counts inner corners; ``square_m`` is the side of a square in metres (None: the
    extrinsics are in squares; the intrinsics do not depend on it). ``on_image(k, path, gray, corners)`` is called
    after each image (k from 1; corners None when the board was not found): a progress report, or a drawing while
    the image is in memory. InputError names an image whose size differs from the first's.
    """
    cols, rows = board
    model = board_points(cols, rows, 1.0 if square_m is None else square_m)
    views = BoardViews([], [], [], None, board=(cols, rows),
                       info={"chessboard": f"{cols}x{rows}", "square_size_m": square_m, "detector": detector})
    for k, f in enumerate(image_files, start=1):
        gray = read_image(f)
        size = (gray.shape[1], gray.shape[0])
        if views.image_size is None:
            views.image_size = size
        elif size != views.image_size:
            raise InputError(f"image is {size[0]}x{size[1]}, the first image is {views.image_size[0]}x"
                             f"{views.image_size[1]}", source=str(f))
        corners = detect_corners(gray, (cols, rows), detector)
        if corners is None:
            views.not_found.append(str(f))
        else:
            views.names.append(str(f))
            views.object_points.append(model)
            views.image_points.append(corners)
        if on_image is not None:
            on_image(k, f, gray, corners)
    views.info["not_found"] = list(views.not_found)
    return views


def calibrate_images(image_files, board: tuple[int, int], square_m: float | None = None, detector: str = "classic",
                     dist_model: str = "k1k2p1p2k3", fix_aspect: bool = False, on_image=None) -> BoardCalibration:
    """Chessboard calibration of image files: :func:`detect_boards`, then :func:`calibrate` on the views found.

    DegenerateDataError when fewer than 2 boards are found, saying how many and that ``board`` counts inner
    corners (a board of 10 x 7 squares has 9 x 6 inner corners).

    Example: ``calibrate_images(sorted(glob("left*.jpg")), (9, 6), square_m=0.025).calibration.intrinsics``.
    """
    as_choice(dist_model, tuple(DIST_MODELS), "dist_model")
    views = detect_boards(image_files, board, square_m, detector, on_image)
    views.info = {"dist_model": dist_model, **views.info}
    if len(views.image_points) < 2:
        cols, rows = views.board
        raise DegenerateDataError(
            f"the {cols}x{rows} board was found in {len(views.image_points)} of {len(image_files)} images; "
            f"calibration needs at least 2 views. The size counts inner corners (where four squares meet): a "
            f"board of {cols + 1}x{rows + 1} squares is {cols}x{rows}; check it, and try detector='sb' (--detector sb)")
    return BoardCalibration(views, calibrate(views.object_points, views.image_points, views.image_size,
                                             dist_model=dist_model, fix_aspect=fix_aspect))


def load_corner_views(corner_files, model_points_file, image_size: tuple[int, int]) -> BoardViews:
    """Views from corner files (rows of x y pairs, as Zhang's data1.txt) and one target file (rows of x y
    pairs, Z = 0, or x y z), in the same order. InputError names a file whose corner count differs."""
    table = read_table(model_points_file)
    model = _points_in(table, model_points_file, 3 if table.shape[1] == 3 else 2)
    if model.shape[1] == 2:
        model = np.hstack([model, np.zeros((model.shape[0], 1))])
    views = BoardViews([], [], [], as_image_size(image_size),
                       info={"model_points": str(model_points_file), "corner_files": len(corner_files)})
    for f in corner_files:
        pts = _points_in(read_table(f), f, 2)
        if pts.shape[0] != model.shape[0]:
            raise InputError(f"holds {pts.shape[0]} corners but {model_points_file} holds {model.shape[0]} "
                             "target points (same order expected)", source=str(f))
        views.names.append(str(f))
        views.object_points.append(model)
        views.image_points.append(pts)
    return views


def _points_in(table, path, dims: int) -> np.ndarray:
    try:
        return corners_from_rows(table, dims)
    except InputError as exc:
        raise exc.with_source(str(path)) from None


def calibrate_corner_files(corner_files, model_points_file, image_size: tuple[int, int],
                           dist_model: str = "k1k2p1p2k3", fix_aspect: bool = False) -> BoardCalibration:
    """Planar calibration from corner files (:func:`load_corner_views`), e.g. Zhang's data1..5.txt."""
    as_choice(dist_model, tuple(DIST_MODELS), "dist_model")
    views = load_corner_views(corner_files, model_points_file, image_size)
    views.info = {"dist_model": dist_model, **views.info}
    return BoardCalibration(views, calibrate(views.object_points, views.image_points, views.image_size,
                                             dist_model=dist_model, fix_aspect=fix_aspect))
