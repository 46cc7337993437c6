"""The pure-rotation homography model of a PTZ camera and its fits (docs/pan.md).

A camera that turns about its optical centre maps pixels by ``x2 ~ K R12 K^-1 x1`` with
``R12 = B2^T B1`` (:func:`ptzcal.geometry.rotations.relative_rotation`). Each image k has a head pose
``B_k = Ry(ψ_k) Rx(τ_k) Rz(ρ_k)`` (camera-to-base): pan ψ about the vertical axis (positive turns the
optical axis right), tilt τ about the panned horizontal axis (positive up) and, for the ``full``
motion only, roll ρ about the optical axis (positive turns the image x axis towards the image y axis,
clockwise as seen from behind the camera). The first image has ψ1 = 0, ρ1 = 0 and the given
absolute tilt τ1 (default 0), so every angle is reported relative to the first image.

Motions (``motion=``, degrees of freedom per image after the first; "model" is the PTZ model file):
``pan`` (1: ψ, tilts fixed at τ1), ``pan-tilt`` (2: ψ, τ - τ1), ``full`` (3: ψ, τ - τ1, ρ).
Shared intrinsics: K known, or the focal length f (square pixels, principal point fixed), optionally
with the principal point (3+ images with rotations about two axes; Hartley 1997, "Self-calibration
of stationary cameras").

Pipeline on matched points: the checks and robust homography of :mod:`ptzcal.geometry.homography`
(``cv2.findHomography`` with MAGSAC on coordinates centred at the principal point) for the inliers, an
initial rotation (and focal length from a grid search on the orthogonality of ``K^-1 H K``), then
Levenberg-Marquardt (:mod:`ptzcal.geometry.small_lsq`, numpy) of the one-sided reprojection error in the second
image with a soft-L1 loss, a trimmed linear polish and standard errors ``sigma^2 (J^T J)^-1``.

Example
-------
>>> import numpy as np
>>> from ptzcal.geometry.camera import Intrinsics
>>> from ptzcal.geometry.homography import rotation_homography, transfer
>>> from ptzcal.geometry.rotations import relative_rotation
>>> cam = Intrinsics.from_focal(1000.0, 1280, 960)
>>> rng = np.random.default_rng(0)
>>> x1 = rng.uniform([0, 0], [1280, 960], (200, 2))
>>> x2 = transfer(rotation_homography(cam.K, relative_rotation(0, 0, np.radians(5), 0)), x1)
>>> fit = fit_rotation(x1, x2, cam)
>>> (np.round([fit.pan_deg, fit.tilt_deg], 6) + 0.0).tolist()
[5.0, 0.0]
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import DegenerateDataError, EstimationError, InputError, PtzcalError, PtzcalWarning
from .aim import pixels_from_rays, rays_from_pixels
from .camera import Intrinsics
from .homography import (
    COVERAGE_GRID,
    MIN_FAR_PAIR_MATCHES,
    MIN_MATCHES,
    check_parallax,
    check_spread,
    error_cells,
    focal_grid_search,
    inlier_coverage,
    robust_homography,
    transfer,
)
from .limits import MAX_FOCAL_PX, MAX_PIXEL_PX, MIN_FOCAL_PX
from .rotations import (
    AngleDegrees,
    Rx,
    Ry,
    base_from_camera,
    nearest_rotation,
    pan_tilt_from_direction,
    rotvec_from_rotation,
)
from .small_lsq import median
from .validate import as_choice, as_count, as_finite, as_image_size, as_matrix, as_points, as_positive

#: the head motions a fit estimates (``motion=``), and their parameters per image after the first
MOTIONS = ("pan", "pan-tilt", "full")
_NPAR = {"pan": 1, "pan-tilt": 2, "full": 3}
#: robust-loss scale (px)
LOSS_SCALE_PX = 1.5
#: RMS (px) of the spatially smooth systematic error assumed in matched positions (a displacement field of
#: degree <= 2 over the image, independent per pair; docs/pan.md "Standard errors"). It does not average down
#: with more matches: it is what bounds the focal length's accuracy at small rotations. Calibrated on the
#: rendered real photographs of benchmarks/bench_rotation_sweep.py (SIFT, 1280x960).
SYSTEMATIC_PX = 0.01
#: focal lengths (px) a rotation fit accepts, and the largest pixel coordinate of a match
FOCAL_RANGE_PX = (MIN_FOCAL_PX, MAX_FOCAL_PX)  # (geometry/limits.py)
MAX_PIXEL = MAX_PIXEL_PX


# ----------------------------------------------------------------------------------------- the model
def head_angles_from_rotation(R12, tilt1: float = 0.0) -> tuple[float, float, float]:
    """Pan, tilt and roll change (radians) of the head that turns by ``R12`` from pose (0, tilt1).

    ``B2 = B1 R12^T`` with ``B1 = base_from_camera(0, tilt1)``; the optical axis ``B2 [0, 0, 1]`` gives the
    absolute pan ψ2 and tilt τ2 (:func:`pan_tilt_from_direction`), and roll is what is left:
    ``Rz(ρ) = (Ry(ψ2) Rx(τ2))^T B2``. Returns ``(ψ2, τ2 - tilt1, ρ)``; exact inverse of
    ``R12 = base_from_camera(ψ2, τ2, ρ)^T base_from_camera(0, tilt1)`` away from τ2 = ±90°.
    """
    R12 = as_matrix(R12, (3, 3), "R12")
    rotvec_from_rotation(R12)  # InputError unless a proper rotation
    tilt1 = _scalar_angle(tilt1, "tilt1")
    B2 = base_from_camera(0.0, tilt1) @ R12.T
    psi2, tau2 = pan_tilt_from_direction(B2[:, 2])
    M = (Ry(psi2) @ Rx(tau2)).T @ B2
    return float(psi2), float(tau2 - tilt1), float(np.arctan2(M[1, 0], M[0, 0]))


def _scalar_angle(a, name: str) -> float:
    arr = as_finite(a, name)
    if arr.ndim:
        raise InputError(f"{name} must be one angle in radians, got shape {arr.shape}")
    return float(arr)


def _angles_from_params(theta: np.ndarray, motion: str, tilt1: float, n_images: int):
    """Absolute (ψ, τ, ρ) per image, shape (n_images,), from per-image parameters (n-1, k)."""
    t = theta.reshape(n_images - 1, _NPAR[motion])
    zero = np.zeros(1)
    psi = np.concatenate([zero, t[:, 0]])
    dtau = np.concatenate([zero, t[:, 1]]) if t.shape[1] > 1 else np.zeros(n_images)
    rho = np.concatenate([zero, t[:, 2]]) if t.shape[1] > 2 else np.zeros(n_images)
    return psi, tilt1 + dtau, rho


def _params_from_rotations(R1k: np.ndarray, motion: str, tilt1: float) -> np.ndarray:
    """Per-image parameters (n-1, k) approximating rotations R_1k (n-1, 3, 3) in the given motion."""
    rows = [head_angles_from_rotation(R, tilt1) for R in R1k]  # a handful of images, not points
    return np.asarray(rows)[:, :_NPAR[motion]]


# ------------------------------------------------------------------------------------ result objects
@dataclass
class ImageRotation:
    """One image's pose relative to the first (radians), with standard errors (radians)."""

    index: int
    pan: float
    tilt: float
    roll: float
    R_1k: np.ndarray
    pan_se: float | None = None
    tilt_se: float | None = None
    roll_se: float | None = None


@dataclass
class RotationFit(AngleDegrees):
    """Result of a rotation fit of two or more images of a camera turning about its centre.

    Angles in radians (``*_deg`` properties in degrees): ``pan`` = ψ2 - ψ1 (positive: turned right),
    ``tilt`` = τ2 - τ1 (positive: turned up), ``roll`` (``full`` motion) for the second image; every
    image relative to the first in ``images``. ``standard_errors`` holds sigma (J^T J)^-1 based
    standard errors of every estimated quantity (radians or pixels).
    """

    motion: str
    tilt1: float
    intrinsics: Intrinsics
    focal_estimated: bool
    center_estimated: bool
    images: list[ImageRotation]
    matches: int
    inliers: int
    rms_px: float
    homography_rms_px: float
    pure_rotation: bool
    standard_errors: dict
    residuals: list = field(default_factory=list, repr=False)   # per pair (n_inliers, 2) px
    pairs: list[MatchedPair] = field(default_factory=list, repr=False)  # per pair: points, homography, inliers
    consistency_residual: float | None = None
    consistency_se: float | None = None
    covariance: np.ndarray | None = field(default=None, repr=False)  # per-image angles, then [focal] [ox, oy]
    features: str | None = None  # what matched the images (ptzcal.features.estimate_rotation), None for given matches
    #: the intrinsics whose lens distortion was removed from the matches before the fit (``pairs`` and
    #: ``residuals`` are in its ideal pinhole pixels, :func:`undistorted_pixels`); None without distortion
    undistorted_with: Intrinsics | None = field(default=None, repr=False)
    #: the poorest pair's coverage of the image by its inliers: cells_fraction, hull_fraction (None: no image size)
    coverage: dict | None = None
    #: largest factor by which the cluster-robust errors raised a standard error (1: none)
    standard_error_factor: float = 1.0

    @property
    def R12(self) -> np.ndarray:
        return self.images[1].R_1k

    @property
    def pan(self) -> float:
        return self.images[1].pan

    @property
    def tilt(self) -> float:
        return self.images[1].tilt

    @property
    def roll(self) -> float:
        return self.images[1].roll

    @property
    def focal_px(self) -> float:
        return self.intrinsics.fx

    def _angles(self, im: ImageRotation) -> tuple[dict, dict]:
        out = {"pan_deg": float(np.degrees(im.pan)), "tilt_deg": float(np.degrees(im.tilt))}
        se = {"pan_deg": _deg(im.pan_se)}
        if self.motion != "pan":
            se["tilt_deg"] = _deg(im.tilt_se)
        if self.motion == "full":
            out["roll_deg"] = float(np.degrees(im.roll))
            se["roll_deg"] = _deg(im.roll_se)
        return out, se

    def as_dict(self) -> dict:
        """The mapping the CLI writes (degrees and pixels)."""
        shared_se = {k: v for k, v in self.standard_errors.items() if v is not None}
        out: dict = {}
        if len(self.images) == 2:
            ang, se = self._angles(self.images[1])
            out.update(ang)
            shared_se = {**se, **shared_se}
        out["focal_px"] = self.intrinsics.fx
        out["focal_estimated"] = self.focal_estimated
        if self.center_estimated:
            out["principal_point"] = [self.intrinsics.ox, self.intrinsics.oy]
        out.update(model=self.motion, first_tilt_deg=float(np.degrees(self.tilt1)), matches=self.matches,
                   inliers=self.inliers, rms_px=self.rms_px, homography_rms_px=self.homography_rms_px,
                   pure_rotation=self.pure_rotation, standard_errors=shared_se,
                   standard_error_factor=self.standard_error_factor)
        if self.coverage is not None:
            out["inlier_coverage"] = dict(self.coverage)
        if len(self.images) > 2:
            rows = []
            for im in self.images[1:]:
                ang, se = self._angles(im)
                rows.append({"image": im.index + 1, **ang, "standard_errors": se})
            out["images"] = rows
            if self.consistency_residual is not None:
                out["consistency_residual_deg"] = float(np.degrees(self.consistency_residual))
                out["consistency_standard_error_deg"] = _deg(self.consistency_se)
        out["intrinsics"] = self.intrinsics.as_dict()
        if self.intrinsics.image_size is not None:  # what `model add-zoom` checks against the model's image size
            out["image_width"], out["image_height"] = self.intrinsics.image_size
        if self.intrinsics.distortion:  # the lens the matches were undistorted through (kept by `model add-zoom`)
            out["distortion"] = {"model": self.intrinsics.distortion_model,
                                 "coefficients": list(self.intrinsics.distortion)}
        if self.features is not None:
            out["features"] = self.features
        return out


def _deg(x):
    return None if x is None else float(np.degrees(x))


# -------------------------------------------------------------------------------- the joint fit
#: largest systematic error floor accepted (px): beyond any image, and its square stays finite
MAX_SYSTEMATIC_PX = 1e6


@dataclass
class MatchedPair:
    """The checked matches of one image pair and their robust homography (:func:`prepare_pairs`).

    ``i < j``: image indices (0-based); ``pts_i``, ``pts_j``: matched pixels (N, 2) in images i and j;
    ``homography``: (3, 3) pixels of image i to pixels of image j (det 1); ``inlier``: (N,) bool, the
    homography's inliers (the points the rotation is fitted to); ``homography_rms_px``: their RMS transfer
    error; ``where``: the pair's name in messages (a file name, or "images 1-3").
    """

    i: int
    j: int
    pts_i: np.ndarray
    pts_j: np.ndarray
    homography: np.ndarray
    inlier: np.ndarray
    homography_rms_px: float
    where: str | None = None

    @property
    def n_inliers(self) -> int:
        return int(self.inlier.sum())

    @property
    def inliers_i(self) -> np.ndarray:
        return self.pts_i[self.inlier]

    @property
    def inliers_j(self) -> np.ndarray:
        return self.pts_j[self.inlier]


def fit_rotation(pts1, pts2, intrinsics: Intrinsics | None = None, *, image_size=None, motion: str = "pan-tilt",
                 tilt1: float = 0.0, estimate_focal: bool | None = None, systematic_px: float = SYSTEMATIC_PX,
                 spatial_errors: bool = True, source: str | None = None) -> RotationFit:
    """Fit the rotation (and focal length when K is unknown) between two images from matches.

    ``pts1``, ``pts2``: matched pixels (N, 2), N >= 8. ``intrinsics``: known K; with None, the focal
    length is self-calibrated with square pixels and the principal point at the image centre of
    ``image_size`` (width, height). ``tilt1``: absolute tilt of the first image (radians).
    See :func:`fit_rotations` for the N-image version and the errors raised.
    """
    return fit_rotations([(0, 1, pts1, pts2)], 2, intrinsics, image_size=image_size, motion=motion, tilt1=tilt1,
                         estimate_focal=estimate_focal, systematic_px=systematic_px, spatial_errors=spatial_errors,
                         source=source)


def fit_rotations(pairs, n_images: int, intrinsics: Intrinsics | None = None, *, image_size=None,
                  motion: str = "pan-tilt", tilt1: float = 0.0, estimate_focal: bool | None = None,
                  estimate_center: bool = False, systematic_px: float = SYSTEMATIC_PX,
                  spatial_errors: bool = True, source: str | None = None) -> RotationFit:
    """Jointly fit every image's rotation relative to image 0 and the shared intrinsics.

    ``pairs``: list of ``(i, j, pts_i, pts_j)`` matched pixels between images i < j (each (N, 2));
    every image must be connected to image 0 through pairs. ``motion``: ``pan`` / ``pan-tilt`` / ``full``
    (:data:`MOTIONS`). All rotations and the shared focal length (and principal point with
    ``estimate_center``) are one ``least_squares`` problem on the one-sided reprojection error
    ``x_j - π(K R_ij K^-1 x_i)`` with ``R_ij = B_j^T B_i``. Steps: :func:`resolve_intrinsics` (known K, known
    focal or unknown), :func:`prepare_pairs` (checks and robust homographies), an initial guess from the
    homographies, the robust solve and its trimmed polish, the pure-rotation check, the covariance.

    Standard errors: ``sigma^2 (J^T J)^-1`` (independent errors, sigma from the residuals with 2n - p
    degrees of freedom) plus the propagated effect of a smooth systematic error field of RMS
    ``systematic_px`` in each pair's matches (:func:`systematic_covariance`; 0 turns it off); with
    ``spatial_errors`` (default) each variance is raised to its cluster-robust value over 8 x 8 image cells when
    that is larger (:func:`cluster_robust_covariance`: matches on one object share their errors; the factor is
    ``standard_error_factor``). ``coverage``: the poorest pair's share of the image cells and area covered by
    its inliers; a PtzcalWarning when below ``POOR_CELLS_FRACTION`` or ``POOR_HULL_FRACTION``.

    Raises InputError (bad shapes, unknown motion), EstimationError (too few matches, the rotation model
    does not fit: "rotation model leaves 27.3 px RMS ..."), DegenerateDataError (focal or principal
    point not determined: rotation too small, or all rotations about one axis).
    """
    try:
        return _fit_rotations(pairs, n_images, intrinsics, image_size=image_size, motion=motion, tilt1=tilt1,
                              estimate_focal=estimate_focal, estimate_center=estimate_center,
                              systematic_px=systematic_px, spatial_errors=spatial_errors, source=source)
    except PtzcalError:
        raise
    except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:  # a singular K or non-finite step
        raise EstimationError(f"the rotation fit failed numerically ({exc}): the matches do not determine a "
                              "rotation", source=source) from None


def _fit_rotations(pairs, n_images, intrinsics, *, image_size, motion, tilt1, estimate_focal, estimate_center,
                   systematic_px, spatial_errors, source) -> RotationFit:
    as_choice(motion, MOTIONS, "motion")
    n_images = as_count(n_images, "number of images", 2)
    tilt1 = _scalar_angle(tilt1, "tilt1 (the first image's tilt)")
    systematic_px = _check_systematic(systematic_px)
    _check_pairs(pairs, n_images)
    intrinsics, estimate_focal = resolve_intrinsics(intrinsics, image_size=image_size, estimate_focal=estimate_focal)
    if estimate_center:
        check_center_estimable(n_images, motion, source)
    prepared = prepare_pairs(pairs, intrinsics, source)
    pinhole = intrinsics.replace(distortion_model="none", distortion=())  # the pairs are undistorted
    problem = _Problem(prepared, n_images, pinhole, motion, tilt1, estimate_focal, estimate_center)
    x0 = _initial_guess(problem, source)
    solved = _solve(problem, x0, source)
    rms_px, homography_rms_px = _check_pure_rotation(problem, solved.x, source)
    cov, factor = _covariance_of(problem, solved, systematic_px, spatial_errors, source)
    fit = _result(problem, solved.x, cov, rms_px, homography_rms_px, intrinsics)
    fit.standard_error_factor = float(factor.max())
    fit.coverage = _coverage(prepared, intrinsics.image_size, source)
    return fit


#: the inliers of a pair cover the image poorly below these fractions (of grid cells, of the area in their hull)
POOR_CELLS_FRACTION, POOR_HULL_FRACTION = 0.25, 0.15


def _coverage(prepared: list[MatchedPair], image_size, source) -> dict | None:
    """The poorest coverage of the image by any pair's inliers (in its first image), warning when it is poor."""
    if image_size is None:
        return None
    covers = [inlier_coverage(p.inliers_i, image_size) for p in prepared]
    k = int(np.argmin([c[0] for c in covers]))
    cells, hull = covers[k]
    if cells < POOR_CELLS_FRACTION or hull < POOR_HULL_FRACTION:
        where = source or prepared[k].where or f"images {prepared[k].i + 1}-{prepared[k].j + 1}"
        warnings.warn(f"{where}: the inliers cover {cells:.0%} of the image's {COVERAGE_GRID}x{COVERAGE_GRID} cells "
                      f"and {hull:.0%} of its area: they sit on one part of the scene, whose errors are shared, so "
                      "the standard errors come from the scatter between image cells; for a firmer answer use "
                      "images whose overlap has texture spread over the frame (a wider overlap, or a turn towards "
                      "the texture)", PtzcalWarning, stacklevel=4)
    return {"cells_fraction": float(cells), "hull_fraction": float(hull)}


def _check_systematic(systematic_px) -> float:
    if systematic_px == 0:
        return 0.0
    try:
        systematic_px = as_positive(systematic_px, "systematic_px")
    except InputError:
        raise InputError(f"systematic_px must be a non-negative number, got {systematic_px!r}") from None
    if systematic_px > MAX_SYSTEMATIC_PX:  # its square enters the covariance
        raise InputError(f"systematic_px must be at most {MAX_SYSTEMATIC_PX:g} px, got {systematic_px!r}")
    return systematic_px


class IntrinsicsSizeError(InputError):
    """The intrinsics are for another image size than the images (refused before any fit)."""


def resolve_intrinsics(intrinsics: Intrinsics | None = None, focal_px: float | None = None, image_size=None,
                       estimate_focal: bool | None = None) -> tuple[Intrinsics, bool]:
    """The camera a rotation fit starts from, decided once: known K, known focal length, or unknown.

    - ``intrinsics`` (known K): used as given (its image size completed from ``image_size`` when it has none);
    - ``focal_px``: square pixels, principal point at the centre of ``image_size``;
    - neither: the focal length is estimated (square pixels, principal point at the image centre of
      ``image_size``; the start value max(w, h) is replaced by the fit's initial guess).

    ``estimate_focal`` (None: only when unknown) may also ask to refine a known focal length. Returns
    ``(intrinsics, estimate_focal)``. InputError for both ``intrinsics`` and ``focal_px``, a focal length
    outside ``FOCAL_RANGE_PX``, or no image size where one is needed; :class:`IntrinsicsSizeError` when the
    intrinsics' image size is not ``image_size``.

    >>> cam, estimated = resolve_intrinsics(image_size=(640, 480))
    >>> estimated, (cam.ox, cam.oy)
    (True, (319.5, 239.5))
    """
    if intrinsics is not None and focal_px is not None:
        raise InputError("give either intrinsics or focal_px, not both")
    if intrinsics is not None and not isinstance(intrinsics, Intrinsics):
        raise InputError(f"intrinsics must be an Intrinsics, got {type(intrinsics).__name__}")
    if focal_px is not None:
        focal_px = as_positive(focal_px, "focal_px", "pixels")
    if image_size is not None:
        image_size = as_image_size(image_size)
    if intrinsics is None and image_size is None:
        raise InputError("image_size (width, height) is needed when the intrinsics are not given")
    if intrinsics is None:
        w, h = image_size
        intrinsics = Intrinsics.from_focal(float(focal_px or max(w, h)), int(w), int(h))
        estimate_focal = focal_px is None if estimate_focal is None else estimate_focal
    elif intrinsics.image_size is None and image_size is not None:
        intrinsics = intrinsics.replace(image_width=image_size[0], image_height=image_size[1])
    elif image_size is not None and tuple(intrinsics.image_size) != tuple(image_size):
        (iw, ih), (w, h) = intrinsics.image_size, image_size
        raise IntrinsicsSizeError(f"the intrinsics are for {iw}x{ih} images, but the images are {w}x{h}: give the "
                                  f"intrinsics of {w}x{h} images (of a resized image: fx, fy, ox, oy scaled by the size"
                                  " ratio)")
    if not all(FOCAL_RANGE_PX[0] <= abs(f) <= FOCAL_RANGE_PX[1] for f in (intrinsics.fx, intrinsics.fy)):
        raise InputError(f"focal lengths must be within {FOCAL_RANGE_PX[0]:g} to {FOCAL_RANGE_PX[1]:g} px for a "
                         f"rotation fit, got fx={intrinsics.fx:g}, fy={intrinsics.fy:g}")
    return intrinsics, bool(estimate_focal)


# ---- step 1: prepare the pairs
def prepare_pairs(pairs, intrinsics: Intrinsics, source: str | None = None) -> list[MatchedPair]:
    """Check every pair's matches and fit its robust homography (on coordinates centred at the principal point).

    ``pairs``: ``(i, j, pts_i, pts_j)`` as for :func:`fit_rotations`. With distortion in ``intrinsics`` the
    points are undistorted first (:func:`undistorted_pixels`): the pairs hold ideal pinhole pixels. A pair of
    consecutive images (j = i + 1) must pass (:func:`check_spread`, :func:`robust_homography`,
    :func:`check_parallax`: their errors are raised naming the pair); a pair further apart is optional and is
    left out when it fails or has fewer than ``MIN_FAR_PAIR_MATCHES`` (32) inliers (the images may not overlap).
    """
    center = np.array([intrinsics.ox, intrinsics.oy])
    prepared = []
    for i, j, p1, p2 in pairs:
        p1, p2 = _pair_points(i, j, p1, p2, source)
        p1, p2 = undistorted_pixels(intrinsics, p1), undistorted_pixels(intrinsics, p2)
        where = source if len(pairs) == 1 else f"images {i + 1}-{j + 1}"
        try:
            for k, p in ((i, p1), (j, p2)):
                check_spread(p, k + 1, source=where)
            H, mask, rms_h = robust_homography(p1, p2, center, source=where)
            check_parallax(p1, p2, H, mask, center, source=where)
        except (EstimationError, DegenerateDataError):
            if j == i + 1:
                raise
            continue  # images further apart may not overlap: such a pair is optional
        if j > i + 1 and mask.sum() < MIN_FAR_PAIR_MATCHES:
            continue
        prepared.append(MatchedPair(i, j, p1, p2, H, mask, rms_h, where))
    return prepared


def has_distortion(intrinsics: Intrinsics) -> bool:
    """True when the intrinsics carry a non-zero lens distortion."""
    return any(c != 0 for c in intrinsics.distortion)


def undistorted_pixels(intrinsics: Intrinsics, pixels) -> np.ndarray:
    """Pixels (N, 2) of an ideal pinhole camera with the same K: ``K d`` for the undistorted ray d of each pixel.

    OpenCV's distortion model inverted (:func:`ptzcal.geometry.aim.rays_from_pixels`, iterated to convergence),
    as ``cv2.undistortPoints(..., P=K)``; the pixels unchanged without distortion.

    >>> cam = Intrinsics(fx=800, fy=800, ox=320, oy=240, distortion_model="plumb_bob", distortion=(-0.265, 0, 0, 0))
    >>> undistorted_pixels(cam, [[320.0, 240.0], [600.0, 400.0]]).round(2).tolist()
    [[320.0, 240.0], [613.95, 407.97]]
    """
    px = np.asarray(pixels, dtype=np.float64)
    if not has_distortion(intrinsics) or not len(px):
        return px
    return (rays_from_pixels(intrinsics, px) @ intrinsics.K.T)[:, :2]


def distorted_pixels(intrinsics: Intrinsics, pixels) -> np.ndarray:
    """The inverse of :func:`undistorted_pixels`: where ideal pinhole pixels (N, 2) appear in the distorted image."""
    px = np.asarray(pixels, dtype=np.float64)
    if not has_distortion(intrinsics) or not len(px):
        return px
    return pixels_from_rays(intrinsics, np.column_stack([px, np.ones(len(px))]) @ intrinsics.K_inv.T)


def _pair_points(i: int, j: int, p1, p2, source) -> tuple[np.ndarray, np.ndarray]:
    """The matched pixels of pair (i, j) as float arrays (N, 2) of one shape, within MAX_PIXEL."""
    p1 = as_points(p1, 2, f"image {i + 1} points")
    p2 = as_points(p2, 2, f"image {j + 1} points")
    if p1.shape != p2.shape:
        raise InputError(f"matched point arrays must have the same shape, got {p1.shape} and {p2.shape}")
    for k, p in ((i, p1), (j, p2)):
        if p.size and np.abs(p).max() > MAX_PIXEL:
            raise InputError(f"image {k + 1} points must lie within {MAX_PIXEL:g} px of the image, got "
                             f"{np.abs(p).max():g}", source=source)
    return p1, p2


class _Problem:
    """The least-squares problem over the inliers of every pair.

    Parameters ``x``: the per-image angles of images 1..n-1 (``_NPAR[motion]`` each: ψ[, τ - τ1[, ρ]]), then the
    focal length (``estimate_focal``), then the principal point (``estimate_center``). Residuals (2n,): the
    one-sided reprojection error ``π(K R_ij K^-1 x_i) - x_j`` of every inlier, u and v interleaved.
    """

    def __init__(self, prepared: list[MatchedPair], n_images: int, intrinsics: Intrinsics, motion: str,
                 tilt1: float, estimate_focal: bool, estimate_center: bool):
        self.prepared, self.n_images, self.intrinsics = prepared, n_images, intrinsics
        self.motion, self.tilt1 = motion, tilt1
        self.estimate_focal, self.estimate_center = estimate_focal, estimate_center
        self.n_rot = (n_images - 1) * _NPAR[motion]
        self.pair_of_point = np.concatenate([np.full(p.n_inliers, k) for k, p in enumerate(prepared)])
        self.x_i = np.concatenate([p.inliers_i for p in prepared])
        self.x_j = np.concatenate([p.inliers_j for p in prepared])
        self.pair_i = np.array([p.i for p in prepared])
        self.pair_j = np.array([p.j for p in prepared])

    @property
    def names(self) -> list[str]:
        return [f"theta{k}" for k in range(self.n_rot)] + (["focal_px"] if self.estimate_focal else []) + \
            (["ox", "oy"] if self.estimate_center else [])

    def pack(self, theta, focal_px: float) -> np.ndarray:
        x = list(theta) + ([focal_px] if self.estimate_focal else [])
        x += [self.intrinsics.ox, self.intrinsics.oy] if self.estimate_center else []
        return np.asarray(x, dtype=np.float64)

    def unpack(self, x):
        """``(ψ, τ, ρ, K)``: absolute angles per image (n_images,) and the camera matrix of ``x``."""
        psi, tau, rho = _angles_from_params(x[:self.n_rot], self.motion, self.tilt1, self.n_images)
        k = self.n_rot
        f = None
        if self.estimate_focal:
            f, k = x[k], k + 1
        c = x[k:k + 2] if self.estimate_center else None
        return psi, tau, rho, _K(self.intrinsics, f, c)

    def residuals(self, x, sel=slice(None)) -> np.ndarray:
        psi, tau, rho, K = self.unpack(x)
        B = base_from_camera(psi, tau, rho)
        R = np.swapaxes(B[self.pair_j], 1, 2) @ B[self.pair_i]           # R_ij = B_j^T B_i per pair
        H = K @ R @ np.linalg.inv(K)
        return (transfer(H[self.pair_of_point[sel]], self.x_i[sel]) - self.x_j[sel]).ravel()


# ---- step 2: the initial guess
def _initial_guess(problem: _Problem, source) -> np.ndarray:
    """Focal length (when estimated) from each homography's grid search (median), rotations chained from image 0."""
    intr = problem.intrinsics
    center = np.array([intr.ox, intr.oy])
    width = intr.image_width or 2 * intr.ox + 1
    f0 = intr.fx
    if problem.estimate_focal:
        f0 = median([focal_grid_search(p.homography, center, width) for p in problem.prepared])
    K0 = _K(intr, f0 if problem.estimate_focal else None, None)
    R_init = _chain_rotations(problem.prepared, problem.n_images, K0, source)
    if problem.estimate_center:
        _check_two_axes(R_init[1:], source)
    theta0 = _params_from_rotations(R_init[1:], problem.motion, problem.tilt1).ravel()
    return problem.pack(theta0, f0)


# ---- step 3: solve
@dataclass
class _Solution:
    x: np.ndarray          # the polished parameters
    jac: np.ndarray        # (2m, p) Jacobian of the polish at x, over the kept points
    fun: np.ndarray        # (2m,) residuals of the polish at x
    keep: np.ndarray       # (n,) bool: the points the polish (and the covariance) uses


def _solve(problem: _Problem, x0: np.ndarray, source) -> _Solution:
    """Soft-L1 robust fit, then a trimmed linear polish without gross rotation outliers (> 3 robust sigma)."""
    from .small_lsq import least_squares  # numpy LM: scipy.optimize costs 0.5 s to import (issue 16)

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        r0 = problem.residuals(x0)
    if not np.all(np.isfinite(x0)) or not np.all(np.isfinite(r0)):
        raise EstimationError("the initial rotation gives no finite prediction: the matches do not describe a rotation",
                              source=source)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # a trial step may map points to infinity
        robust = least_squares(problem.residuals, x0, loss="soft_l1", f_scale=LOSS_SCALE_PX, x_scale="jac",
                               method="trf")
    r = robust.fun.reshape(-1, 2)
    norm = np.hypot(r[:, 0], r[:, 1])
    scale = max(1.4826 * median(norm), 0.05)
    keep = norm <= max(3.0 * scale, 2.0 * LOSS_SCALE_PX)
    if keep.sum() < max(MIN_MATCHES, x0.size + 2):
        keep = np.ones(len(norm), bool)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        polish = least_squares(problem.residuals, robust.x, kwargs={"sel": keep}, x_scale="jac", method="lm")
    x = polish.x
    if not np.all(np.isfinite(x)):
        raise EstimationError("the rotation fit diverged (non-finite parameters)", source=source)
    if problem.estimate_focal and not x[problem.n_rot] > 0:
        raise EstimationError(f"the focal length estimate went to {x[problem.n_rot]:.4g} px (not positive): the "
                              "matches are not those of a camera turning about its centre (a mirrored or flipped "
                              "image?)", source=source)
    return _Solution(x, polish.jac, polish.fun, keep)


# ---- step 4: the pure-rotation check
def _check_pure_rotation(problem: _Problem, x: np.ndarray, source) -> tuple[float, float]:
    """``(rms_px, homography_rms_px)`` of the rotation fit and of the free homographies, over every inlier.

    A pure rotation is a constrained homography: it may not fit much worse than the free one (RMS at most
    ``1.5 rms_h + 1`` px); EstimationError ("the camera moved, or the scene is too close") otherwise.
    """
    all_r = problem.residuals(x).reshape(-1, 2)
    rms = float(np.sqrt(np.mean(np.sum(all_r * all_r, axis=1))))
    prepared = problem.prepared
    rms_h = float(np.sqrt(np.average([p.homography_rms_px ** 2 for p in prepared],
                                     weights=[p.n_inliers for p in prepared])))
    if not rms <= 1.5 * rms_h + 1.0:
        motion = problem.motion
        hint = "" if motion == "full" else \
            f" (or the camera rolled: the {motion} motion has no roll; fit the full motion)"
        raise EstimationError(f"rotation model leaves {rms:.1f} px RMS (a free homography leaves {rms_h:.1f} px): "
                              f"the camera moved, or the scene is too close{hint}", source=source)
    return rms, rms_h


# ---- step 5: the covariance
def _covariance_of(problem: _Problem, solved: _Solution, systematic_px: float, spatial: bool,
                   source) -> tuple[np.ndarray, np.ndarray]:
    """``sigma^2 (J^T J)^-1`` of the polished fit plus the systematic floor (:func:`systematic_covariance`), with
    each parameter's variance raised to its cluster-robust one over image cells when that is larger
    (:func:`cluster_robust_covariance`, ``spatial``). Returns the covariance and each standard error's factor."""
    J = solved.jac
    dof = max(J.shape[0] - J.shape[1], 1)
    sigma2 = float(np.sum(solved.fun ** 2) / dof)
    keep = solved.keep

    def floor():  # evaluated once the fit is known to determine every parameter
        if systematic_px <= 0:
            return 0.0
        return systematic_covariance(J, problem.x_j[keep], problem.pair_of_point[keep], systematic_px)

    cov = _covariance(J, sigma2, problem.names, solved.x, problem.estimate_focal, problem.estimate_center, source,
                      floor)
    if not (np.all(np.isfinite(cov)) and np.all(np.diag(cov) >= 0)):
        raise EstimationError("the standard errors of the rotation fit are not finite: the matches do not determine "
                              "the parameters", source=source)
    if not spatial:
        return cov, np.ones(len(cov))
    clusters = problem.pair_of_point[keep] * (4 * COVERAGE_GRID ** 2) + _cells(problem, keep)
    factor = np.sqrt(np.maximum(1.0, np.diag(cluster_robust_covariance(J, solved.fun, clusters)) /
                                np.maximum(np.diag(cov), 1e-300)))
    return cov * np.outer(factor, factor), factor


def _cells(problem: _Problem, keep: np.ndarray) -> np.ndarray:
    """The error cell of each kept point in its pair's first image (:func:`ptzcal.geometry.homography.error_cells`)."""
    return error_cells(problem.x_i[keep], problem.intrinsics.image_size)


def cluster_robust_covariance(J, residuals, clusters) -> np.ndarray:
    """Parameter covariance of a least-squares fit whose errors are correlated within clusters of points.

    The sandwich ``(J^T J)^-1 [G / (G - 1) sum_g (J_g^T r_g)(J_g^T r_g)^T] (J^T J)^-1`` over the G clusters
    (Liang and Zeger 1986; the linearised equivalent of a block bootstrap that resamples whole clusters).
    ptzcal's clusters are image cells: neighbouring matches share their errors (a parallax layer, a lens
    distortion residue, a moving branch), which independent-error formulas count as independent evidence.

    ``J``: (2n, p) Jacobian of the residuals (u, v of each point interleaved); ``residuals`` (2n,);
    ``clusters`` (n,) a label per point. Returns (p, p).
    """
    J = np.asarray(J, dtype=np.float64)
    r = np.asarray(residuals, dtype=np.float64)
    scale = np.linalg.norm(J, axis=0)
    scale = np.where(scale == 0, 1.0, scale)
    Js = J / scale
    bread = np.linalg.inv(Js.T @ Js)
    labels, index = np.unique(np.repeat(np.asarray(clusters), 2), return_inverse=True)
    score = np.zeros((len(labels), J.shape[1]))
    np.add.at(score, index, Js * r[:, None])                                 # J_g^T r_g of every cluster
    G = len(labels)
    meat = score.T @ score * (G / max(G - 1, 1))
    return bread @ meat @ bread / np.outer(scale, scale)


def _result(problem: _Problem, x: np.ndarray, cov: np.ndarray, rms_px: float, homography_rms_px: float,
            given: Intrinsics) -> RotationFit:
    se = np.sqrt(np.diag(cov))
    psi, tau, rho, K = problem.unpack(x)
    B = base_from_camera(psi, tau, rho)
    R1k = np.swapaxes(B, 1, 2) @ B[0]
    k, tilt1, n_rot = _NPAR[problem.motion], problem.tilt1, problem.n_rot
    images = [ImageRotation(0, 0.0, 0.0, 0.0, np.eye(3), 0.0, 0.0, 0.0)]
    for m in range(1, problem.n_images):
        s = se[(m - 1) * k:(m - 1) * k + k]
        images.append(ImageRotation(m, float(psi[m]), float(tau[m] - tilt1), float(rho[m]), R1k[m],
                                    float(s[0]), float(s[1]) if k > 1 else None, float(s[2]) if k > 2 else None))
    shared_se = {}
    if problem.estimate_focal:
        shared_se["focal_px"] = float(se[n_rot])
    if problem.estimate_center:
        shared_se["ox"], shared_se["oy"] = float(se[-2]), float(se[-1])
    intr = Intrinsics.from_K(K, image_width=given.image_width, image_height=given.image_height,
                             distortion_model=given.distortion_model, distortion=given.distortion)
    prepared = problem.prepared
    all_r = problem.residuals(x).reshape(-1, 2)
    residuals = np.split(all_r, np.cumsum([p.n_inliers for p in prepared])[:-1])
    return RotationFit(motion=problem.motion, tilt1=float(tilt1), intrinsics=intr,
                       focal_estimated=problem.estimate_focal, center_estimated=problem.estimate_center,
                       images=images, matches=int(sum(len(p.pts_i) for p in prepared)),
                       inliers=int(sum(p.n_inliers for p in prepared)), rms_px=rms_px,
                       homography_rms_px=homography_rms_px, pure_rotation=True, standard_errors=shared_se,
                       residuals=residuals, pairs=prepared, covariance=cov,
                       undistorted_with=given if has_distortion(given) else None)

def _check_pairs(pairs, n_images: int) -> None:
    """InputError unless ``pairs`` is a non-empty list of (i, j, pts_i, pts_j) with 0 <= i < j < n_images."""
    try:
        ok = not isinstance(pairs, (str, bytes, dict)) and len(pairs) > 0
    except TypeError:
        ok = False
    if not ok:
        raise InputError(f"pairs must be a non-empty list of (i, j, pts_i, pts_j), got {pairs!r:.60}")
    for k, pair in enumerate(pairs):
        ok = isinstance(pair, (tuple, list)) and len(pair) == 4
        if ok:
            i, j = pair[0], pair[1]
            ok = all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in (i, j)) and \
                0 <= i < j < n_images
        if not ok:
            raise InputError(f"pair {k} must be (i, j, pts_i, pts_j) with image indices 0 <= i < j < {n_images}, "
                             f"got {pair!r:.80}")


def check_center_estimable(n_images: int, motion: str, source=None) -> None:
    """DegenerateDataError unless 3+ images in a motion that turns about two axes (before any work is done)."""
    if n_images < 3 or motion == "pan":
        why = "a pair has only one rotation axis" if n_images < 3 else "the pan model turns about one axis"
        raise DegenerateDataError(f"the principal point cannot be estimated: {why} "
                                  "(use 3+ images turning about two axes, or drop --estimate-center)", source=source)


def _K(intrinsics: Intrinsics, f, c) -> np.ndarray:
    K = intrinsics.K.copy()
    if f is not None:
        K[0, 0] = K[1, 1] = f
    if c is not None:
        K[0, 2], K[1, 2] = c[0], c[1]
    return K


def _chain_rotations(prepared, n_images: int, K, source) -> np.ndarray:
    """Initial R_1k for every image: nearest rotation to K^-1 H K per pair, chained from image 0."""
    Kinv = np.linalg.inv(K)
    return chain_rotations({(p.i, p.j): nearest_rotation(Kinv @ p.homography @ K) for p in prepared}, n_images,
                           source)


def chain_rotations(edges: dict, n_images: int, source=None) -> np.ndarray:
    """Rotations R_0k (n_images, 3, 3) of every image from pairwise ones, ``edges[(i, j)] = R_ij`` (camera-i rays
    to camera-j rays), chained breadth-first from image 0; EstimationError naming the images no pair reaches."""
    R: list = [None] * n_images
    R[0] = np.eye(3)
    changed = True
    while changed:  # breadth-first over the (tiny) image graph
        changed = False
        for (i, j), Rij in edges.items():
            if R[i] is not None and R[j] is None:
                R[j], changed = Rij @ R[i], True
            elif R[j] is not None and R[i] is None:
                R[i], changed = Rij.T @ R[j], True
    missing = [k + 1 for k in range(n_images) if R[k] is None]
    if missing:
        raise EstimationError(f"image(s) {', '.join(map(str, missing))} share no matches with the others",
                              source=source)
    return np.asarray(R)


def systematic_covariance(J, pts, pair_index, rms_px: float, degree: int = 2) -> np.ndarray:
    """Parameter covariance caused by a smooth systematic error in the matched positions.

    Model: the measured positions of pair k carry, besides independent noise, a displacement field
    ``e_k = Q_k c_k`` spanned by the 2D polynomials of degree <= ``degree`` in each coordinate (m = 12 fields
    for degree 2), ``Q_k`` orthonormal over that pair's points, ``c_k ~ N(0, s_k^2 I)`` with
    ``s_k^2 = rms_px^2 n_k / m`` so that the field's RMS over the n_k points is ``rms_px``. Such a field
    (interpolation or lens-distortion residue, rolling shutter, ...) does not average down with more
    matches. The linearised least-squares estimate moves by ``-(J^T J)^-1 J^T e``, hence
    ``cov = (J^T J)^-1 [sum_k s_k^2 (J^T Q_k)(J^T Q_k)^T] (J^T J)^-1``.

    ``J``: (2n, p) Jacobian of the residuals (u, v per point); ``pts`` (n, 2) pixels where the residuals are
    measured; ``pair_index`` (n,) the pair of each point. Returns (p, p).
    """
    pts = np.asarray(pts, dtype=np.float64)
    scale = np.linalg.norm(J, axis=0)
    scale = np.where(scale == 0, 1.0, scale)
    Js = J / scale
    JtJ_inv = np.linalg.inv(Js.T @ Js)
    ex = [(i, j) for i in range(degree + 1) for j in range(degree + 1 - i)]
    m = 2 * len(ex)
    middle = np.zeros((J.shape[1], J.shape[1]))
    # one independent field per pair (a handful of pairs); bincount, not np.unique, which imports numpy.ma
    for k in np.flatnonzero(np.bincount(np.asarray(pair_index, dtype=np.intp))):
        sel = np.flatnonzero(pair_index == k)
        p = pts[sel]
        c = (p - p.mean(0)) / np.maximum(p.std(0), 1e-9)                  # conditioned coordinates
        mono = np.stack([c[:, 0] ** i * c[:, 1] ** j for i, j in ex], axis=1)  # (n_k, m / 2)
        A = np.zeros((2 * len(sel), m))
        A[0::2, :m // 2] = mono                                           # u component fields
        A[1::2, m // 2:] = mono                                           # v component fields
        rows = (2 * sel[:, None] + np.arange(2)).ravel()
        # G = J^T Q with A = Q R: Q = A L^-T where A^T A = L L^T, so G = (L^-1 A^T J)^T
        # (R = L^T); a Cholesky of the 12x12 A^T A instead of a QR of A (17x faster, the same G G^T)
        try:
            L = np.linalg.cholesky(A.T @ A)
            G = np.linalg.solve(L, A.T @ Js[rows]).T                      # (p, m)
        except np.linalg.LinAlgError:                                     # (nearly) dependent fields: the QR
            G = Js[rows].T @ np.linalg.qr(A)[0]
        middle += rms_px ** 2 * len(sel) / m * (G @ G.T)
    return (JtJ_inv @ middle @ JtJ_inv) / np.outer(scale, scale)


def _covariance(J, sigma2, names, x, estimate_focal, estimate_center, source, floor=0.0) -> np.ndarray:
    """sigma^2 (J^T J)^-1 (+ ``floor``), refusing parameters the data do not determine (with a message that says
    which)."""
    # scale columns so the condition number reflects the geometry, not the units
    scale = np.linalg.norm(J, axis=0)
    scale = np.where(scale == 0, 1.0, scale)
    Js = J / scale
    if not np.all(np.isfinite(Js)):
        raise EstimationError("the rotation fit's Jacobian is not finite: the matches do not describe a rotation",
                              source=source)
    s = np.linalg.svd(Js, compute_uv=False)
    if s[-1] < 1e-8 * s[0]:
        if estimate_focal or estimate_center:
            raise DegenerateDataError(
                "the rotation is too small (or about the optical axis only) to determine the "
                f"{'focal length' if estimate_focal else 'principal point'}: give --focal or --intrinsics",
                source=source)
        raise DegenerateDataError("the matches do not determine the rotation", source=source)
    cov = np.linalg.inv(Js.T @ Js) / np.outer(scale, scale) * sigma2 + (floor() if callable(floor) else floor)
    if estimate_focal:
        kf = names.index("focal_px")
        f_se = float(np.sqrt(cov[kf, kf]))
        if f_se > 0.25 * abs(x[kf]):
            raise DegenerateDataError(
                f"the focal length is not determined (f = {x[kf]:.0f} +- {f_se:.0f} px): the rotation is too "
                "small; give --focal or --intrinsics", source=source)
    return cov


def rotation_angle_between(Ra, Rb) -> float:
    """Angle (radians) of the rotation ``Ra^T Rb``."""
    return float(np.linalg.norm(rotvec_from_rotation(np.asarray(Ra).T @ np.asarray(Rb))))


def _check_two_axes(R1k, source, min_spread_deg: float = 3.0) -> None:
    """DegenerateDataError unless the rotations turn about at least two distinct axes."""
    rv = rotvec_from_rotation(R1k)
    ang = np.linalg.norm(rv, axis=1)
    axes = rv[ang > np.radians(0.5)] / ang[ang > np.radians(0.5), None]
    spread = 0.0
    if len(axes) >= 2:
        s = np.linalg.svd(axes, compute_uv=False)  # second singular value ~ sin(angle between axes)
        spread = float(np.degrees(np.arcsin(min(1.0, s[1] / s[0]))))
    if spread < min_spread_deg:
        raise DegenerateDataError(
            f"all rotations are about one axis (axes within {spread:.1f} deg of each other): the principal "
            "point is not determined; turn the camera about two axes, or drop --estimate-center", source=source)


def rotation_from_params(theta, motion: str, tilt1: float) -> np.ndarray:
    """R12 of one pair from its angle parameters (ψ2[, τ2 - τ1[, ρ2]]) in ``motion``."""
    psi, tau, rho = _angles_from_params(np.asarray(theta, dtype=np.float64), motion, tilt1, 2)
    B = base_from_camera(psi, tau, rho)
    return B[1].T @ B[0]


def pairwise_consistency(fit_ab: RotationFit, fit_bc: RotationFit, fit_ac: RotationFit) -> tuple[float, float]:
    """Angle (radians) of ``R_ac^T R_bc R_ab`` and its standard error, from three independent pair fits.

    The standard error propagates each fit's angle covariance (numerical Jacobian of the residual
    rotation vector) and is taken along the residual's direction. Each fit's rotation is rebuilt from
    its angles and its own ``tilt1`` (the absolute tilt of its first image).
    """
    fits = [fit_ab, fit_bc, fit_ac]
    thetas = [np.array([f.pan, f.tilt, f.roll][:_NPAR[f.motion]]) for f in fits]

    def resid(ts):
        R = [rotation_from_params(t, f.motion, f.tilt1) for t, f in zip(ts, fits, strict=True)]
        return rotvec_from_rotation(R[2].T @ R[1] @ R[0])

    e = resid(thetas)
    cov_e = np.zeros((3, 3))
    for k, f in enumerate(fits):
        Jk = np.zeros((3, thetas[k].size))
        for c in range(thetas[k].size):
            d = np.zeros_like(thetas[k])
            d[c] = 1e-7
            ts = [t.copy() for t in thetas]
            ts[k] = thetas[k] + d
            Jk[:, c] = (resid(ts) - e) / 1e-7
        cov_e += Jk @ f.covariance[:thetas[k].size, :thetas[k].size] @ Jk.T
    angle = float(np.linalg.norm(e))
    u = e / angle if angle > 0 else np.array([0.0, 1.0, 0.0])
    return angle, float(np.sqrt(u @ cov_e @ u))
