"""The pure-rotation homography model of a PTZ camera and its fits (design section 4).

A camera that turns about its optical centre maps pixels by ``x2 ~ K R12 K^-1 x1`` with
``R12 = B2^T B1`` (:func:`ptzcal.geometry.rotations.relative_rotation`). Each image k has a head pose
``B_k = Ry(ψ_k) Rx(τ_k) Rz(ρ_k)`` (camera-to-base): pan ψ about the vertical axis (positive turns the
optical axis right), tilt τ about the panned horizontal axis (positive up) and, for the ``full``
model only, roll ρ about the optical axis (positive turns the image x axis towards the image y axis,
clockwise as seen from behind the camera). The first image has ψ1 = 0, ρ1 = 0 and the given
absolute tilt τ1 (default 0), so every angle is reported relative to the first image.

Models (degrees of freedom per image after the first):
``pan`` (1: ψ, tilts fixed at τ1), ``pan-tilt`` (2: ψ, τ - τ1), ``full`` (3: ψ, τ - τ1, ρ).
Shared intrinsics: K known, or the focal length f (square pixels, principal point fixed), optionally
with the principal point (3+ images with rotations about two axes; Hartley 1997, "Self-calibration
of stationary cameras").

Pipeline on matched points: robust homography (``cv2.findHomography`` with MAGSAC on coordinates
centred at the principal point) for the inliers, an initial rotation (and focal length from a
grid search on the orthogonality of ``K^-1 H K``), then ``scipy.optimize.least_squares`` of the
one-sided reprojection error in the second image with a soft-L1 loss, a trimmed linear polish and
standard errors ``sigma^2 (J^T J)^-1``.

Example
-------
>>> import numpy as np
>>> from ptzcal.geometry.camera import Intrinsics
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

from dataclasses import dataclass, field

import numpy as np

from ..errors import DegenerateDataError, EstimationError, InputError, PtzcalError
from .camera import Intrinsics
from .rotations import Rx, Ry, Rz, base_from_camera, pan_tilt_from_direction, rotvec_from_rotation
from .validate import as_choice, as_count, as_finite, as_image_size, as_matrix, as_points, as_positive

MODELS = ("pan", "pan-tilt", "full")
_NPAR = {"pan": 1, "pan-tilt": 2, "full": 3}
MIN_MATCHES = 8
#: robust homography threshold (px) and robust-loss scale (px)
HOMOGRAPHY_THRESHOLD_PX = 3.0
LOSS_SCALE_PX = 1.5
#: RMS (px) of the spatially smooth systematic error assumed in matched positions (a displacement field of
#: degree <= 2 over the image, independent per pair; docs/pan.md "Standard errors"). It does not average down
#: with more matches: it is what bounds the focal length's accuracy at small rotations. Calibrated on the
#: rendered real photographs of benchmarks/bench_rotation_sweep.py (SIFT, 1280x960).
SYSTEMATIC_PX = 0.01
#: focal lengths (px) a rotation fit accepts, and the largest pixel coordinate of a match
FOCAL_RANGE_PX = (1e-6, 1e9)
MAX_PIXEL = 1e9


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


def head_bases(pan, tilt, roll) -> np.ndarray:
    """Camera-to-base rotations ``B = Ry(ψ) Rx(τ) Rz(ρ)`` (radians, broadcast); (..., 3, 3)."""
    return Ry(pan) @ Rx(tilt) @ Rz(roll)


def head_angles_from_rotation(R12, tilt1: float = 0.0) -> tuple[float, float, float]:
    """Pan, tilt and roll change (radians) of the head that turns by ``R12`` from pose (0, tilt1).

    ``B2 = B1 R12^T`` with ``B1 = base_from_camera(0, tilt1)``; the optical axis ``B2 [0, 0, 1]`` gives the
    absolute pan ψ2 and tilt τ2 (:func:`pan_tilt_from_direction`), and roll is what is left:
    ``Rz(ρ) = (Ry(ψ2) Rx(τ2))^T B2``. Returns ``(ψ2, τ2 - tilt1, ρ)``; exact inverse of
    ``R12 = head_bases(ψ2, τ2, ρ)^T base_from_camera(0, tilt1)`` away from τ2 = ±90°.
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


def _angles_from_params(theta: np.ndarray, model: str, tilt1: float, n_images: int):
    """Absolute (ψ, τ, ρ) per image, shape (n_images,), from per-image parameters (n-1, k)."""
    t = theta.reshape(n_images - 1, _NPAR[model])
    zero = np.zeros(1)
    psi = np.concatenate([zero, t[:, 0]])
    dtau = np.concatenate([zero, t[:, 1]]) if t.shape[1] > 1 else np.zeros(n_images)
    rho = np.concatenate([zero, t[:, 2]]) if t.shape[1] > 2 else np.zeros(n_images)
    return psi, tilt1 + dtau, rho


def _params_from_rotations(R1k: np.ndarray, model: str, tilt1: float) -> np.ndarray:
    """Per-image parameters (n-1, k) approximating rotations R_1k (n-1, 3, 3) in the given model."""
    rows = [head_angles_from_rotation(R, tilt1) for R in R1k]  # a handful of images, not points
    return np.asarray(rows)[:, :_NPAR[model]]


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
class RotationFit:
    """Result of a rotation fit of two or more images of a camera turning about its centre.

    Angles in radians (``*_deg`` properties in degrees): ``pan`` = ψ2 - ψ1 (positive: turned right),
    ``tilt`` = τ2 - τ1 (positive: turned up), ``roll`` (``full`` model) for the second image; every
    image relative to the first in ``images``. ``standard_errors`` holds sigma (J^T J)^-1 based
    standard errors of every estimated quantity (radians or pixels).
    """

    model: str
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
    pairs: list = field(default_factory=list, repr=False)       # per pair dict: i, j, pts, inlier mask
    consistency_residual: float | None = None
    consistency_se: float | None = None
    covariance: np.ndarray | None = field(default=None, repr=False)  # of the per-image angle parameters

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
    def pan_deg(self) -> float:
        return float(np.degrees(self.pan))

    @property
    def tilt_deg(self) -> float:
        return float(np.degrees(self.tilt))

    @property
    def roll_deg(self) -> float:
        return float(np.degrees(self.roll))

    @property
    def focal_px(self) -> float:
        return self.intrinsics.fx

    def _angles(self, im: ImageRotation) -> tuple[dict, dict]:
        out = {"pan_deg": float(np.degrees(im.pan)), "tilt_deg": float(np.degrees(im.tilt))}
        se = {"pan_deg": _deg(im.pan_se)}
        if self.model != "pan":
            se["tilt_deg"] = _deg(im.tilt_se)
        if self.model == "full":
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
        out.update(model=self.model, first_tilt_deg=float(np.degrees(self.tilt1)), matches=self.matches,
                   inliers=self.inliers, rms_px=self.rms_px, homography_rms_px=self.homography_rms_px,
                   pure_rotation=self.pure_rotation, standard_errors=shared_se)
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
        return out


def _deg(x):
    return None if x is None else float(np.degrees(x))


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
    apart = float(np.median(np.linalg.norm(transfer(T @ H2c @ np.linalg.inv(T), first) - transfer(H, first), axis=1)))
    lo, hi = np.percentile(first, [5, 95], axis=0)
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


# -------------------------------------------------------------------------------- the joint fit
#: largest systematic error floor accepted (px): beyond any image, and its square stays finite
MAX_SYSTEMATIC_PX = 1e6


def fit_rotation(pts1, pts2, intrinsics: Intrinsics | None = None, *, image_size=None, model: str = "pan-tilt",
                 tilt1: float = 0.0, estimate_focal: bool | None = None, systematic_px: float = SYSTEMATIC_PX,
                 source: str | None = None) -> RotationFit:
    """Fit the rotation (and focal length when K is unknown) between two images from matches.

    ``pts1``, ``pts2``: matched pixels (N, 2), N >= 8. ``intrinsics``: known K; with None, the focal
    length is self-calibrated with square pixels and the principal point at the image centre of
    ``image_size`` (width, height). ``tilt1``: absolute tilt of the first image (radians).
    See :func:`fit_rotations` for the N-image version and the errors raised.
    """
    return fit_rotations([(0, 1, pts1, pts2)], 2, intrinsics, image_size=image_size, model=model, tilt1=tilt1,
                         estimate_focal=estimate_focal, systematic_px=systematic_px, source=source)


def _check_model(model: str) -> None:
    as_choice(model, MODELS, "model")


def fit_rotations(pairs, n_images: int, intrinsics: Intrinsics | None = None, *, image_size=None,
                  model: str = "pan-tilt", tilt1: float = 0.0, estimate_focal: bool | None = None,
                  estimate_center: bool = False, systematic_px: float = SYSTEMATIC_PX,
                  source: str | None = None) -> RotationFit:
    try:
        return _fit_rotations(pairs, n_images, intrinsics, image_size=image_size, model=model, tilt1=tilt1,
                              estimate_focal=estimate_focal, estimate_center=estimate_center,
                              systematic_px=systematic_px, source=source)
    except PtzcalError:
        raise
    except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:  # a singular K or non-finite step
        raise EstimationError(f"the rotation fit failed numerically ({exc}): the matches do not determine a "
                              "rotation", source=source) from None



def _fit_rotations(pairs, n_images: int, intrinsics: Intrinsics | None = None, *, image_size=None,
                   model: str = "pan-tilt", tilt1: float = 0.0, estimate_focal: bool | None = None,
                   estimate_center: bool = False, systematic_px: float = SYSTEMATIC_PX,
                   source: str | None = None) -> RotationFit:
    """Jointly fit every image's rotation relative to image 0 and the shared intrinsics.

    ``pairs``: list of ``(i, j, pts_i, pts_j)`` matched pixels between images i < j (each (N, 2));
    every image must be connected to image 0 through pairs. All rotations and the shared focal length
    (and principal point with ``estimate_center``) are one ``least_squares`` problem on the one-sided
    reprojection error ``x_j - π(K R_ij K^-1 x_i)`` with ``R_ij = B_j^T B_i``.

    Standard errors: ``sigma^2 (J^T J)^-1`` (independent errors, sigma from the residuals with 2n - p
    degrees of freedom) plus the propagated effect of a smooth systematic error field of RMS
    ``systematic_px`` in each pair's matches (:func:`systematic_covariance`; 0 turns it off).

    Raises InputError (bad shapes, unknown model), EstimationError (too few matches, the rotation model
    does not fit: "rotation model leaves 27.3 px RMS ..."), DegenerateDataError (focal or principal
    point not determined: rotation too small, or all rotations about one axis).
    """
    _check_model(model)
    n_images = as_count(n_images, "number of images", 2)
    tilt1 = _scalar_angle(tilt1, "tilt1 (the first image's tilt)")
    if systematic_px != 0:
        try:
            systematic_px = as_positive(systematic_px, "systematic_px")
        except InputError:
            raise InputError(f"systematic_px must be a non-negative number, got {systematic_px!r}") from None
        if systematic_px > MAX_SYSTEMATIC_PX:  # its square enters the covariance
            raise InputError(f"systematic_px must be at most {MAX_SYSTEMATIC_PX:g} px, got {systematic_px!r}")
    if intrinsics is not None and not isinstance(intrinsics, Intrinsics):
        raise InputError(f"intrinsics must be an Intrinsics, got {type(intrinsics).__name__}")
    if image_size is not None:
        image_size = as_image_size(image_size)
    _check_pairs(pairs, n_images)
    if intrinsics is not None and not all(FOCAL_RANGE_PX[0] <= abs(f) <= FOCAL_RANGE_PX[1]
                                          for f in (intrinsics.fx, intrinsics.fy)):
        raise InputError(f"focal lengths must be within {FOCAL_RANGE_PX[0]:g} to {FOCAL_RANGE_PX[1]:g} px for a "
                         f"rotation fit, got fx={intrinsics.fx:g}, fy={intrinsics.fy:g}")
    if intrinsics is None and image_size is None:
        raise InputError("image_size (width, height) is needed when the intrinsics are not given")
    if intrinsics is None:
        w, h = image_size
        intrinsics = Intrinsics.from_focal(float(max(w, h)), int(w), int(h))  # focal replaced below
        estimate_focal = True if estimate_focal is None else estimate_focal
    estimate_focal = bool(estimate_focal)
    width = intrinsics.image_width or (image_size[0] if image_size is not None else 2 * intrinsics.ox + 1)
    if estimate_center:
        check_center_estimable(n_images, model, source)
    # ---- validate, robust homography per pair, initial pairwise rotations
    center = np.array([intrinsics.ox, intrinsics.oy])
    prepared = []
    for i, j, p1, p2 in pairs:
        p1 = as_points(p1, 2, f"image {i + 1} points")
        p2 = as_points(p2, 2, f"image {j + 1} points")
        if p1.shape != p2.shape:
            raise InputError(f"matched point arrays must have the same shape, got {p1.shape} and {p2.shape}")
        for k, p in ((i, p1), (j, p2)):
            if p.size and np.abs(p).max() > MAX_PIXEL:
                raise InputError(f"image {k + 1} points must lie within {MAX_PIXEL:g} px of the image, got "
                                 f"{np.abs(p).max():g}", source=source)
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
        if j > i + 1 and mask.sum() < 4 * MIN_MATCHES:
            continue
        prepared.append(dict(i=i, j=j, pts1=p1, pts2=p2, H=H, mask=mask, rms_h=rms_h, where=where))
    f0 = intrinsics.fx
    if estimate_focal:
        f0 = float(np.median([focal_grid_search(p["H"], center, width) for p in prepared]))
    K0 = _K(intrinsics, f0 if estimate_focal else None, None)
    R_init = _chain_rotations(prepared, n_images, K0, source)
    if estimate_center:
        _check_two_axes(R_init[1:], source)
    theta0 = _params_from_rotations(R_init[1:], model, tilt1).ravel()

    # ---- the least-squares problem
    I = np.concatenate([np.full(p["mask"].sum(), k) for k, p in enumerate(prepared)])
    X1 = np.concatenate([p["pts1"][p["mask"]] for p in prepared])
    X2 = np.concatenate([p["pts2"][p["mask"]] for p in prepared])
    pi = np.array([p["i"] for p in prepared])
    pj = np.array([p["j"] for p in prepared])
    n_rot = theta0.size
    x0 = list(theta0)
    if estimate_focal:
        x0.append(f0)
    if estimate_center:
        x0 += [intrinsics.ox, intrinsics.oy]
    x0 = np.asarray(x0, dtype=np.float64)

    def unpack(x):
        psi, tau, rho = _angles_from_params(x[:n_rot], model, tilt1, n_images)
        k = n_rot
        f = None
        if estimate_focal:
            f, k = x[k], k + 1
        c = x[k:k + 2] if estimate_center else None
        return psi, tau, rho, _K(intrinsics, f, c)

    def residuals(x, sel=slice(None)):
        psi, tau, rho, K = unpack(x)
        B = head_bases(psi, tau, rho)
        R = np.swapaxes(B[pj], 1, 2) @ B[pi]                       # R_ij = B_j^T B_i per pair
        H = K @ R @ np.linalg.inv(K)
        return (transfer(H[I[sel]], X1[sel]) - X2[sel]).ravel()

    from scipy.optimize import least_squares

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        r0 = residuals(x0)
    if not np.all(np.isfinite(x0)) or not np.all(np.isfinite(r0)):
        raise EstimationError("the initial rotation gives no finite prediction: the matches do not describe a rotation",
                              source=source)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # a trial step may map points to infinity
        robust = least_squares(residuals, x0, loss="soft_l1", f_scale=LOSS_SCALE_PX, x_scale="jac", method="trf")
    # trimmed linear polish: drop gross rotation outliers (> 3 robust sigma) for the covariance
    r = robust.fun.reshape(-1, 2)
    norm = np.hypot(r[:, 0], r[:, 1])
    scale = max(1.4826 * np.median(norm), 0.05)
    keep = norm <= max(3.0 * scale, 2.0 * LOSS_SCALE_PX)
    if keep.sum() < max(MIN_MATCHES, x0.size + 2):
        keep = np.ones(len(norm), bool)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        polish = least_squares(residuals, robust.x, kwargs={"sel": keep}, x_scale="jac", method="lm")
    x = polish.x
    if not np.all(np.isfinite(x)):
        raise EstimationError("the rotation fit diverged (non-finite parameters)", source=source)
    if estimate_focal and not x[n_rot] > 0:
        raise EstimationError(f"the focal length estimate went to {x[n_rot]:.4g} px (not positive): the matches are "
                              "not those of a camera turning about its centre (a mirrored or flipped image?)",
                              source=source)
    all_r = residuals(x).reshape(-1, 2)
    sq = np.sum(all_r * all_r, axis=1)
    rms = float(np.sqrt(np.mean(sq)))
    rms_h = float(np.sqrt(np.average([p["rms_h"] ** 2 for p in prepared], weights=[p["mask"].sum()
                                                                                     for p in prepared])))
    # a pure rotation is a constrained homography: it may not fit much worse than the free one
    limit = 1.5 * rms_h + 1.0
    pure = rms <= limit
    if not pure:
        hint = "" if model == "full" else f" (or the camera rolled: the {model} model has no roll; try --model full)"
        raise EstimationError(f"rotation model leaves {rms:.1f} px RMS (a free homography leaves {rms_h:.1f} px): "
                              f"the camera moved, or the scene is too close{hint}", source=source)

    # ---- standard errors sigma^2 (J^T J)^-1 from the polished fit
    J = polish.jac
    dof = max(J.shape[0] - J.shape[1], 1)
    sigma2 = float(np.sum(polish.fun ** 2) / dof)
    names = [f"theta{k}" for k in range(n_rot)] + (["focal_px"] if estimate_focal else []) + \
        (["ox", "oy"] if estimate_center else [])
    def floor():  # evaluated once the fit is known to determine every parameter
        return systematic_covariance(J, X2[keep], I[keep], systematic_px) if systematic_px > 0 else 0.0
    cov = _covariance(J, sigma2, names, x, estimate_focal, estimate_center, source, floor)
    if not (np.all(np.isfinite(cov)) and np.all(np.diag(cov) >= 0)):
        raise EstimationError("the standard errors of the rotation fit are not finite: the matches do not determine "
                              "the parameters", source=source)
    se = np.sqrt(np.diag(cov))

    psi, tau, rho, K = unpack(x)
    B = head_bases(psi, tau, rho)
    R1k = np.swapaxes(B, 1, 2) @ B[0]
    k = _NPAR[model]
    images = [ImageRotation(0, 0.0, 0.0, 0.0, np.eye(3), 0.0, 0.0, 0.0)]
    for m in range(1, n_images):
        s = se[(m - 1) * k:(m - 1) * k + k]
        images.append(ImageRotation(m, float(psi[m]), float(tau[m] - tilt1), float(rho[m]), R1k[m],
                                    float(s[0]), float(s[1]) if k > 1 else None, float(s[2]) if k > 2 else None))
    sh = {}
    if estimate_focal:
        sh["focal_px"] = float(se[n_rot])
    if estimate_center:
        sh["ox"], sh["oy"] = float(se[-2]), float(se[-1])
    intr = Intrinsics.from_K(K, image_width=intrinsics.image_width, image_height=intrinsics.image_height,
                             distortion_model=intrinsics.distortion_model, distortion=intrinsics.distortion)
    counts = np.array([p["mask"].sum() for p in prepared])
    res_split = np.split(all_r, np.cumsum(counts)[:-1])
    return RotationFit(model=model, tilt1=float(tilt1), intrinsics=intr, focal_estimated=estimate_focal,
                       center_estimated=estimate_center, images=images,
                       matches=int(sum(len(p["pts1"]) for p in prepared)), inliers=int(counts.sum()),
                       rms_px=rms, homography_rms_px=rms_h, pure_rotation=pure, standard_errors=sh,
                       residuals=res_split, pairs=prepared, covariance=cov[:n_rot, :n_rot])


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


fit_rotations.__doc__ = _fit_rotations.__doc__


def check_center_estimable(n_images: int, model: str, source=None) -> None:
    """DegenerateDataError unless 3+ images in a model that can turn about two axes (before any work is done)."""
    if n_images < 3 or model == "pan":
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
    from .rotations import nearest_rotation

    Kinv = np.linalg.inv(K)
    R = [None] * n_images
    R[0] = np.eye(3)
    edges = {(p["i"], p["j"]): nearest_rotation(Kinv @ p["H"] @ K) for p in prepared}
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
    for k in np.unique(pair_index):  # one independent field per pair (a handful of pairs)
        sel = np.flatnonzero(pair_index == k)
        p = pts[sel]
        c = (p - p.mean(0)) / np.maximum(p.std(0), 1e-9)                  # conditioned coordinates
        mono = np.stack([c[:, 0] ** i * c[:, 1] ** j for i, j in ex], axis=1)  # (n_k, m / 2)
        A = np.zeros((2 * len(sel), m))
        A[0::2, :m // 2] = mono                                           # u component fields
        A[1::2, m // 2:] = mono                                           # v component fields
        Q = np.linalg.qr(A)[0]
        rows = (2 * sel[:, None] + np.arange(2)).ravel()
        G = Js[rows].T @ Q                                                # (p, m)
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


def rotation_of_params(theta, model: str, tilt1: float) -> np.ndarray:
    """R12 of one pair from its angle parameters (ψ2[, τ2 - τ1[, ρ2]]) in ``model``."""
    psi, tau, rho = _angles_from_params(np.asarray(theta, dtype=np.float64), model, tilt1, 2)
    B = head_bases(psi, tau, rho)
    return B[1].T @ B[0]


def pairwise_consistency(fit_ab: RotationFit, fit_bc: RotationFit, fit_ac: RotationFit,
                         tilt_b: float | None = None) -> tuple[float, float]:
    """Angle (radians) of ``R_ac^T R_bc R_ab`` and its standard error, from three independent pair fits.

    The standard error propagates each fit's angle covariance (numerical Jacobian of the residual
    rotation vector) and is taken along the residual's direction. ``tilt_b``: absolute tilt of the
    middle image for the b-c fit (defaults to its fit's ``tilt1``).
    """
    fits = [fit_ab, fit_bc, fit_ac]
    thetas = [np.array([f.pan, f.tilt, f.roll][:_NPAR[f.model]]) for f in fits]

    def resid(ts):
        R = [rotation_of_params(t, f.model, f.tilt1) for t, f in zip(ts, fits, strict=True)]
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
        cov_e += Jk @ f.covariance @ Jk.T
    angle = float(np.linalg.norm(e))
    u = e / angle if angle > 0 else np.array([0.0, 1.0, 0.0])
    return angle, float(np.sqrt(u @ cov_e @ u))
