"""Homographies between two images of a camera turning about its centre, and the checks on matches.

The model: a rotation ``R12`` maps pixels by ``x2 ~ K2 R12 K^-1 x1`` (:func:`rotation_homography`,
:func:`transfer`). The checks run on the matches of one pair before any rotation is fitted:
:func:`check_spread` (matches on one line fix no homography), :func:`robust_homography` (outliers out:
``cv2.findHomography`` with USAC MAGSAC on coordinates centred at the principal point),
:func:`check_parallax` (the outliers agree on a second homography: the camera moved) and
:func:`focal_grid_search` (the focal length that makes a homography a rotation, a start for the fit).

Example
-------
>>> import numpy as np
>>> K = np.array([[800.0, 0, 320], [0, 800, 240], [0, 0, 1]])
>>> H = rotation_homography(K, np.eye(3))
>>> transfer(H, [[10.0, 20.0]]).tolist()
[[10.0, 20.0]]
"""

from __future__ import annotations

import numpy as np

from ..errors import DegenerateDataError, EstimationError, InputError
from .small_lsq import median, percentile
from .validate import as_count, as_matrix, as_points, as_positive

# OpenCV loads on the first robust homography, not with this module: geometry.aim imports the pure-numpy model
# (rotation_homography) and `ptzcal center` does not need OpenCV otherwise (0.1 s of its whole-process time).

#: fewest matches (and inliers) a pair needs
MIN_MATCHES = 8
#: fewest a pair of images that are not consecutive needs to be kept (they may not overlap at all)
MIN_FAR_PAIR_MATCHES = 4 * MIN_MATCHES
#: robust homography threshold (px)
HOMOGRAPHY_THRESHOLD_PX = 3.0


# ----------------------------------------------------------------------------------------- the model
def rotation_homography(K, R12, K2=None) -> np.ndarray:
    """``H = K2 R12 K^-1`` (K2 defaults to K): pixels of image 1 to pixels of image 2; (..., 3, 3)."""
    K = np.asarray(K, dtype=np.float64)
    K2 = K if K2 is None else np.asarray(K2, dtype=np.float64)
    return K2 @ np.asarray(R12, dtype=np.float64) @ np.linalg.inv(K)


def transfer(H, pts) -> np.ndarray:
    """Map pixels (N, 2) by homography H (3, 3), or by per-point homographies (N, 3, 3)."""
    H = np.asarray(H, dtype=np.float64)
    x = np.asarray(pts, dtype=np.float64)
    xh = np.concatenate([x, np.ones((len(x), 1))], axis=1)
    p = xh @ H.T if H.ndim == 2 else np.einsum("nij,nj->ni", H, xh)
    w = p[:, 2:3]
    w = np.where(np.abs(w) < 1e-12, 1e-12, w)  # a point mapped to infinity gets a huge residual, not NaN
    return p[:, :2] / w


# ---------------------------------------------------------------------------------- robust homography
def robust_homography(pts1, pts2, center, threshold_px: float = HOMOGRAPHY_THRESHOLD_PX,
                      source: str | None = None):
    """Outlier rejection: ``cv2.findHomography`` (USAC MAGSAC) on coordinates centred at ``center``.

    Returns ``(H, inlier_mask, rms_px)`` with H in pixel coordinates (image 1 to image 2) and the RMS
    one-sided transfer error of the inliers. EstimationError when fewer than 8 inliers remain.
    """
    import cv2

    pts1, pts2 = as_points(pts1, 2, "image 1 points", 0), as_points(pts2, 2, "image 2 points", 0)
    if pts1.shape != pts2.shape:
        raise InputError(f"matched point arrays must have the same shape, got {pts1.shape} and {pts2.shape}")
    c = as_matrix(center, (2,), "centre")
    threshold_px = as_positive(threshold_px, "homography threshold", "pixels")
    n = len(pts1)
    if n < MIN_MATCHES:
        raise EstimationError(f"too few matches: {n} (need at least {MIN_MATCHES})", source=source)
    if np.allclose(pts1, pts2, atol=1e-9, rtol=0):  # identical images: cv2 is fine but skip the sampling
        return np.eye(3), np.ones(n, bool), 0.0
    try:
        Hc, mask = cv2.findHomography(pts1 - c, pts2 - c, cv2.USAC_MAGSAC, threshold_px, maxIters=5000,
                                      confidence=0.9999)
    except cv2.error as exc:
        raise EstimationError(f"no homography fits the {n} matches (OpenCV: {str(exc).strip().splitlines()[-1]})",
                              source=source) from None
    if Hc is None or mask is None or not np.all(np.isfinite(Hc)) or np.linalg.det(Hc) == 0:
        raise EstimationError(f"no homography fits the {n} matches: the images do not overlap", source=source)
    mask = mask.ravel().astype(bool)
    if mask.sum() < MIN_MATCHES:
        raise EstimationError(f"too few inlier matches: {int(mask.sum())} of {n} (need at least {MIN_MATCHES})",
                              source=source)
    T = np.array([[1.0, 0, c[0]], [0, 1, c[1]], [0, 0, 1]])
    H = T @ Hc @ np.linalg.inv(T)
    H = H / np.cbrt(np.linalg.det(H))
    r = transfer(H, pts1[mask]) - pts2[mask]
    return H, mask, float(np.sqrt(np.mean(np.sum(r * r, axis=1))))


#: collinear matches: second singular value of the centred coordinates below this fraction of the first, or below
#: this RMS (px) off their line
LINE_RATIO, LINE_RMS_PX = 1e-3, 1.0
#: parallax: a second homography needs max(8, this fraction of the matches) of the first one's outliers
PARALLAX_FRACTION = 0.2


def check_spread(pts, image: int, source: str | None = None) -> None:
    """DegenerateDataError when the matched pixels (N, 2) of one image lie on one line (or on one point).

    A line of matches fixes the homography only up to a 1-parameter family (and a rotation's focal length not
    at all): MAGSAC then returns an arbitrary member and the rotation fit blames the camera. Near-collinear:
    the second singular value of the centred coordinates is below ``LINE_RATIO`` of the first, or the points
    lie within ``LINE_RMS_PX`` RMS of their line.
    """
    pts = np.asarray(pts, dtype=np.float64)
    if len(pts) < MIN_MATCHES:  # too few: robust_homography says so
        return
    s = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
    if s[1] <= LINE_RATIO * s[0] or s[1] / np.sqrt(len(pts)) < LINE_RMS_PX:
        raise DegenerateDataError(
            f"the {len(pts)} matches lie on one line in image {image} ({s[1] / np.sqrt(len(pts)):.2g} px RMS off it): "
            "a line does not determine the rotation (or the focal length); use images with texture spread over "
            "the frame", source=source)


def check_parallax(pts1, pts2, H, mask, center, threshold_px: float = HOMOGRAPHY_THRESHOLD_PX,
                   source: str | None = None) -> None:
    """EstimationError when the matches MAGSAC rejected fit a second homography over the same part of the image.

    A camera turning about its centre maps every part of the image by one homography. Parallax (a moving
    centre, or a scene close to a pivot off the optical centre) splits the matches into depth layers, each
    with its own homography; MAGSAC keeps one layer and the rotation fits it with a wrong angle. Wrong
    matches rarely agree on a second homography, and when they do (repeated texture, a moving object)
    they occupy a part of the image of their own. Refused: a second homography (MAGSAC on the outliers)
    with at least max(8, ``PARALLAX_FRACTION`` N) inliers that moves the first one's inliers by a median of
    more than twice the threshold, while at least half of its inliers lie within the 5..95 percentile box of
    the first one's inliers in image 1.
    """
    import cv2

    out = np.flatnonzero(~np.asarray(mask, bool))
    need = max(MIN_MATCHES, int(np.ceil(PARALLAX_FRACTION * len(pts1))))
    if len(out) < need:
        return
    c = np.asarray(center, dtype=np.float64)
    try:
        H2c, mask2 = cv2.findHomography(pts1[out] - c, pts2[out] - c, cv2.USAC_MAGSAC, threshold_px, maxIters=5000,
                                        confidence=0.9999)
    except cv2.error:
        return
    if H2c is None or mask2 is None or not np.all(np.isfinite(H2c)):
        return
    second = out[mask2.ravel().astype(bool)]
    if len(second) < need:
        return
    T = np.array([[1.0, 0, c[0]], [0, 1, c[1]], [0, 0, 1]])
    first = pts1[np.asarray(mask, bool)]
    apart = median(np.linalg.norm(transfer(T @ H2c @ np.linalg.inv(T), first) - transfer(H, first), axis=1))
    lo, hi = percentile(first, [5, 95], axis=0)
    inside = float(np.mean(np.all((pts1[second] >= lo) & (pts1[second] <= hi), axis=1)))
    if apart > 2 * threshold_px and inside >= 0.5:
        raise EstimationError(
            f"the matches fit two different homographies ({len(first)} and {len(second)} matches, {apart:.1f} px "
            "apart over the same part of the image): parallax, so the rotation model leaves one set unexplained: "
            "the camera moved, or the scene is too close to the pivot", source=source)


def focal_grid_search(H, center, image_width: float, lo: float = 0.2, hi: float = 20.0, n: int = 400) -> float:
    """Initial focal length (px) from a homography: the f making ``K^-1 H K`` closest to a rotation.

    ``M(f) = K^-1 H K / det^(1/3)`` is a rotation exactly at the true f for a pure rotation;
    minimise ``||M M^T - I||_F`` over a log-spaced grid of f in [lo, hi] * image_width
    (vectorized over the grid), then one parabolic step on the best three.
    """
    H = as_matrix(H, (3, 3), "homography")
    c = as_matrix(center, (2,), "centre")
    image_width = as_positive(image_width, "image width", "pixels")
    lo, hi = as_positive(lo, "grid start"), as_positive(hi, "grid end")
    n = as_count(n, "grid size", 3)
    if not lo < hi:
        raise InputError(f"the focal grid needs lo < hi, got {lo:g} and {hi:g}")
    with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
        det_H = np.linalg.det(H)
    if not abs(det_H) > 0:
        raise DegenerateDataError("the homography is singular: no focal length makes it a rotation")
    fs = np.geomspace(lo, hi, n) * image_width
    K = np.zeros((n, 3, 3))
    K[:, 0, 0] = K[:, 1, 1] = fs
    K[:, 0, 2], K[:, 1, 2], K[:, 2, 2] = c[0], c[1], 1.0
    Kinv = np.linalg.inv(K)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        M = Kinv @ H @ K
        M = M / np.cbrt(np.linalg.det(M))[:, None, None]
        err = np.linalg.norm(M @ np.swapaxes(M, 1, 2) - np.eye(3), axis=(1, 2))
    err = np.where(np.isfinite(err), err, np.inf)
    if not np.isfinite(err).any():
        raise DegenerateDataError("the homography is (nearly) singular: no focal length makes it a rotation")
    k = int(np.clip(np.argmin(err), 1, n - 2))
    y0, y1, y2 = np.log(err[k - 1:k + 2] + 1e-300)
    den = y0 - 2 * y1 + y2 if np.isfinite([y0, y1, y2]).all() else 0.0
    step = 0.5 * (y0 - y2) / den if den > 0 else 0.0
    logf = np.log(fs[k]) + np.clip(step, -1, 1) * (np.log(fs[1]) - np.log(fs[0]))
    f = float(np.exp(logf))
    if not (np.isfinite(f) and f > 0):
        raise EstimationError("the focal grid search found no focal length that makes the homography a rotation")
    return f


# ------------------------------------------------------------------------------ coverage of the image
#: the image grid (cells per side) over which the matches' coverage is counted and their errors are grouped
COVERAGE_GRID = 8


def image_cells(pts, image_size, grid: int = COVERAGE_GRID) -> np.ndarray:
    """Cell index (N,) of each pixel (N, 2) in a ``grid`` x ``grid`` division of the image (row-major, 0-based).

    ``image_size`` (width, height); pixels outside the image are counted in the nearest border cell.

    >>> image_cells([[0.0, 0.0], [639.0, 479.0], [330.0, 10.0]], (640, 480), grid=2).tolist()
    [0, 3, 1]
    """
    pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    w, h = image_size
    col = np.clip(np.floor((pts[:, 0] + 0.5) * grid / w), 0, grid - 1).astype(np.intp)
    row = np.clip(np.floor((pts[:, 1] + 0.5) * grid / h), 0, grid - 1).astype(np.intp)
    return row * grid + col


def cells_held(cells) -> int:
    """How many distinct cells the cell indices (N,) of :func:`image_cells` occupy (``np.bincount``: ``np.unique``
    would import numpy.ma).

    >>> cells_held([3, 0, 3, 7])
    3
    """
    return int(np.count_nonzero(np.bincount(np.asarray(cells, dtype=np.intp))))


#: fewest cells of error clusters (error_cells): with fewer, the grid is made twice as fine
MIN_ERROR_CELLS = 10


def error_cells(pts, image_size=None) -> np.ndarray:
    """The cell (N,) of each pixel (N, 2) for grouping a fit's errors (cluster-robust standard errors): the
    ``COVERAGE_GRID`` grid of the image, or twice as fine when fewer than ``MIN_ERROR_CELLS`` cells hold points (the
    errors of so few groups are not estimable); without ``image_size``, the grid of the points' bounding box.

    >>> error_cells([[0.0, 0.0], [639.0, 479.0]], (640, 480)).tolist()
    [0, 255]
    """
    pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    if image_size is None:  # no image size: the points' bounding box
        lo = pts.min(axis=0)
        pts, image_size = pts - lo, tuple(np.maximum(np.ptp(pts, axis=0), 1.0) + 1.0)
    cells = image_cells(pts, image_size)
    if cells_held(cells) < MIN_ERROR_CELLS:
        cells = image_cells(pts, image_size, 2 * COVERAGE_GRID)
    return cells


def inlier_coverage(pts, image_size, grid: int = COVERAGE_GRID) -> tuple[float, float]:
    """How much of the image the matched pixels (N, 2) cover: ``(cells_fraction, hull_fraction)``.

    ``cells_fraction``: the fraction of the ``grid`` x ``grid`` cells of the image holding at least one point;
    ``hull_fraction``: the area of the points' convex hull (``cv2.convexHull``) over the image's area. Matches
    bunched on one object (a tree, a building) cover little: their errors are correlated, and they constrain
    the rotation (and the focal length) less than their number suggests.

    >>> inlier_coverage([[0.0, 0.0], [639.0, 0.0], [639.0, 479.0], [0.0, 479.0]], (640, 480), grid=2)
    (1.0, 0.996...)
    """
    import cv2

    pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    w, h = image_size
    if not len(pts):
        return 0.0, 0.0
    cells = cells_held(image_cells(pts, image_size, grid)) / grid ** 2
    hull = cv2.convexHull(pts.astype(np.float32)) if len(pts) >= 3 else None
    area = float(cv2.contourArea(hull)) if hull is not None else 0.0
    return float(cells), area / (w * h)
