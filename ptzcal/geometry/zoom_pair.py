"""Rotation fits with a focal length per image: a camera that turns and zooms (design section 9.1).

Model: pixels map by ``x_j ~ K_j R_ij K_i^-1 x_i`` with ``R_ij = B_j^T B_i`` (the head poses of
:mod:`ptzcal.geometry.rotation_fit`: ``B_k = Ry(ψ_k) Rx(τ_k) Rz(ρ_k)``, image 0 at ψ = ρ = 0 and the given
absolute tilt) and ``K_k = [[f_k, 0, ox_k], [0, f_k, oy_k], [0, 0, 1]]``: square pixels, principal points
known (the image centre by default), one focal length ``f_k`` per image. Matched pixels are ideal pinhole
pixels: distortion, when the intrinsics carry it, is removed before (:func:`undistort_to_pinhole`).

Closed-form start (Agapito, Hayman and Reid 2001, "Self-calibration of rotating and zooming cameras"):
with the principal points subtracted, ``R = K_j^-1 H K_i`` is a rotation, so ``H w_i H^T = λ w_j`` with
``w_k = K_k K_k^T = diag(a_k, a_k, 1)``, ``a_k = f_k^2``. With ``A = H[:, :2] H[:, :2]^T`` and
``C = h3 h3^T`` (h3 the third column), ``M(a_i) = a_i A + C`` must be ``λ diag(a_j, a_j, 1)``: its three
off-diagonal entries and ``M11 - M22`` vanish (four linear equations in ``a_i``, least squares), then
``λ = M33`` and ``a_j = (M11 + M22) / (2 λ)`` (:func:`focals_from_homography`; H maps image i to image j,
checked on synthetic truth in the tests, where the transposed convention gives wrong focal lengths).

Refinement: ``scipy.optimize.least_squares`` of the symmetric transfer error (``x_j - π(H_ij x_i)`` and
``x_i - π(H_ij^-1 x_j)`` for every inlier) with a soft-L1 loss, then a trimmed linear polish and standard
errors ``sigma^2 (J^T J)^-1`` of every angle and focal length.

Example
-------
>>> import numpy as np
>>> from ptzcal.geometry.rotations import relative_rotation
>>> K1, K2 = np.diag([1000.0, 1000.0, 1.0]), np.diag([2500.0, 2500.0, 1.0])
>>> H = K2 @ relative_rotation(0, 0, np.radians(3), np.radians(1)) @ np.linalg.inv(K1)
>>> [round(f, 6) for f in focals_from_homography(H)]
[1000.0, 2500.0]
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import DegenerateDataError, EstimationError, InputError, PtzcalWarning
from .camera import Intrinsics
from .head import head_rotation
from .homography import COVERAGE_GRID
from .rotation_fit import (
    _NPAR,
    LOSS_SCALE_PX,
    MIN_MATCHES,
    MOTIONS,
    ImageRotation,
    _angles_from_params,
    chain_rotations,
    check_parallax,
    check_spread,
    cluster_robust_covariance,
    head_angles_from_rotation,
    robust_homography,
    systematic_covariance,
    transfer,
)
from .rotations import nearest_rotation
from .validate import as_choice, as_finite, as_points

#: a focal length whose standard error exceeds this fraction of it is not determined by the data
MAX_FOCAL_RELATIVE_SE = 0.25
#: a fit whose RMS exceeds FACTOR * rms_h + SLACK px (a free homography's rms_h) but passes the pure-rotation check
#: warns: the model misses something the matches resolve (with Lucas-Kanade matches, a principal point 5 px off)
MISFIT_FACTOR, MISFIT_SLACK_PX = 1.5, 0.05
#: beyond this relative standard error an estimated focal length comes with a warning (the zoom ratio is firmer)
FOCAL_WARN_RELATIVE_SE = 0.001
#: a pure rotation may not fit much worse than a free homography: rms <= FACTOR * rms_h + SLACK px
PURE_ROTATION_FACTOR, PURE_ROTATION_SLACK_PX = 1.5, 1.0


# ------------------------------------------------------------------------------------ closed form
def focals_from_homography(H, center_i=(0.0, 0.0), center_j=(0.0, 0.0)) -> tuple[float, float]:
    """Focal lengths ``(f_i, f_j)`` in pixels of the rotation homography ``H`` (image i to image j) of a
    camera with square pixels and principal points ``center_i``, ``center_j`` (formula in the module
    docstring). EstimationError when the equations give no positive ``f^2`` (a rotation about the optical
    axis only, too small a rotation, or not a rotation).
    """
    H = np.asarray(H, dtype=np.float64)
    if H.shape != (3, 3) or not np.all(np.isfinite(H)):
        raise InputError(f"H must be a finite 3x3 matrix, got shape {H.shape}")
    ci, cj = as_finite(center_i, "centre i"), as_finite(center_j, "centre j")
    Ti = np.array([[1.0, 0, ci[0]], [0, 1, ci[1]], [0, 0, 1]])
    Tj_inv = np.array([[1.0, 0, -cj[0]], [0, 1, -cj[1]], [0, 0, 1]])
    Hc = Tj_inv @ H @ Ti
    # condition: measure focal lengths in units of s (the scale of the translation-like entries)
    s = max(float(np.hypot(Hc[0, 2], Hc[1, 2]) / max(abs(Hc[2, 2]), 1e-300)), 1.0)
    S = np.diag([s, s, 1.0])
    Hn = np.linalg.inv(S) @ Hc @ S
    Hn = Hn / np.cbrt(np.linalg.det(Hn))
    A = Hn[:, :2] @ Hn[:, :2].T
    C = np.outer(Hn[:, 2], Hn[:, 2])
    rows = [(0, 1), (0, 2), (1, 2)]
    a_coef = np.array([A[r] for r in rows] + [A[0, 0] - A[1, 1]])
    c_coef = np.array([C[r] for r in rows] + [C[0, 0] - C[1, 1]])
    denom = float(a_coef @ a_coef)
    a_i = -float(a_coef @ c_coef) / denom if denom > 0 else np.nan
    M = a_i * A + C
    lam = M[2, 2]
    a_j = (M[0, 0] + M[1, 1]) / (2 * lam) if lam != 0 else np.nan
    if not (np.isfinite(a_i) and np.isfinite(a_j) and a_i > 0 and a_j > 0):
        raise EstimationError("the homography gives no positive focal lengths in closed form: the rotation is too "
                              "small or about the optical axis only, or the matches are not a rotation")
    return float(np.sqrt(a_i) * s), float(np.sqrt(a_j) * s)


def undistort_to_pinhole(intrinsics: Intrinsics, pts) -> np.ndarray:
    """Ideal pinhole pixels ``K [x_u, y_u, 1]`` of distorted pixels (N, 2): OpenCV's undistortion of the
    normalized coordinates with the intrinsics' own K. Without distortion the pixels come back unchanged."""
    pts = as_points(pts, 2, "pixels", 0)
    if not any(c != 0 for c in intrinsics.distortion) or not len(pts):
        return pts.copy()
    from .aim import rays_from_pixels

    d = rays_from_pixels(intrinsics, pts)
    return (d @ intrinsics.K.T)[:, :2]


# ------------------------------------------------------------------------------------ result
@dataclass(kw_only=True)
class ZoomImage(ImageRotation):
    """One image of a zoom-aware fit: an :class:`ImageRotation` (pose relative to the first image, radians, and
    standard errors) with its focal length ``focal_px`` and standard error ``focal_se`` (px)."""

    focal_px: float
    focal_se: float | None = None
    focal_ratio: float = 1.0
    focal_ratio_se: float | None = None


@dataclass
class ZoomRotationFit:
    """Result of :func:`fit_zoom_rotations`: every image relative to the first, a focal length per image.

    ``focal_estimated``: whether the focal lengths were estimated (False: given per image, e.g. from a model
    file at known zoom readings). ``rms_px``: RMS length of the symmetric transfer residuals of the inliers;
    ``homography_rms_px`` the same for free homographies. ``covariance``: of the parameters (angles of images 1..,
    radians, then the focal lengths, px), with the systematic floor and the cluster-robust raise;
    ``noise_covariance``: the same for independent Gaussian noise of the residuals' own sigma only, the Cramer-Rao
    bound given these correspondences (``sigma^2 (J^T J)^-1`` for a one-sided fit).
    """

    model: str
    tilt1: float
    images: list[ZoomImage]
    centers: np.ndarray
    focal_estimated: bool
    matches: int
    inliers: int
    rms_px: float
    homography_rms_px: float
    covariance: np.ndarray | None = field(default=None, repr=False)
    noise_covariance: np.ndarray | None = field(default=None, repr=False)
    pairs: list = field(default_factory=list, repr=False)
    residuals: list = field(default_factory=list, repr=False)
    features: str | None = None

    @property
    def pan_deg(self) -> float:
        return float(np.degrees(self.images[1].pan))

    @property
    def tilt_deg(self) -> float:
        return float(np.degrees(self.images[1].tilt))

    @property
    def roll_deg(self) -> float:
        return float(np.degrees(self.images[1].roll))

    @property
    def focals_px(self) -> np.ndarray:
        return np.array([im.focal_px for im in self.images])

    def as_dict(self) -> dict:
        """The mapping ``ptzcal pan --zoom-changed`` writes (degrees and pixels)."""
        out: dict = {}
        if len(self.images) == 2:
            out.update(_angles(self.images[1], self.model))
        rows = []
        for im in self.images:
            row = {"image": im.index + 1, "focal_px": im.focal_px}
            if self.focal_estimated:
                row["focal_px_se"] = im.focal_se
            if im.index > 0:
                row["focal_ratio"] = im.focal_ratio
                if self.focal_estimated:
                    row["focal_ratio_se"] = im.focal_ratio_se
            row["principal_point"] = [float(c) for c in self.centers[im.index]]
            if im.index > 0:
                row.update(_angles(im, self.model))
            rows.append(row)
        out.update(model=self.model, zoom_changed=True, focal_estimated=self.focal_estimated,
                   first_tilt_deg=float(np.degrees(self.tilt1)), matches=self.matches, inliers=self.inliers,
                   rms_px=self.rms_px, homography_rms_px=self.homography_rms_px, pure_rotation=True, images=rows)
        if self.features is not None:
            out["features"] = self.features
        return out


def _angles(im: ZoomImage, model: str) -> dict:
    out = {"pan_deg": float(np.degrees(im.pan)), "tilt_deg": float(np.degrees(im.tilt))}
    se = {"pan_deg": float(np.degrees(im.pan_se))}
    if model != "pan":
        se["tilt_deg"] = float(np.degrees(im.tilt_se))
    if model == "full":
        out["roll_deg"] = float(np.degrees(im.roll))
        se["roll_deg"] = float(np.degrees(im.roll_se))
    out["standard_errors"] = se
    return out


# ------------------------------------------------------------------------------------ the fit
def _bases(psi, tau, rho) -> np.ndarray:
    """Camera-to-base rotations ``Ry(ψ) Rx(τ) Rz(ρ)`` (n, 3, 3)."""
    return head_rotation(psi, tau, 0.0, rho)


def _prepare_pairs(pairs, centers, source, noise=None) -> list[dict]:
    """Robust homography (MAGSAC), spread and parallax checks per pair; the inlier mask, the free fit and the
    pair's noise shares ``(w_i, w_j)`` (:func:`fit_zoom_rotations`)."""
    prepared = []
    noise = [(1.0, 1.0)] * len(pairs) if noise is None else list(noise)
    if len(noise) != len(pairs) or any(len(w) != 2 or min(w) < 0 or max(w) <= 0 for w in noise):
        raise InputError(f"noise must give two variance shares >= 0 (not both 0) per pair, got {noise!r}")
    for (i, j, p1, p2), w in zip(pairs, noise, strict=True):
        p1, p2 = as_points(p1, 2, f"image {i + 1} points", 0), as_points(p2, 2, f"image {j + 1} points", 0)
        check_spread(p1, i + 1, source)
        check_spread(p2, j + 1, source)
        H, mask = zoom_homography(p1, p2, centers[i], centers[j], source)
        fwd = transfer(H, p1[mask]) - p2[mask]
        bwd = transfer(np.linalg.inv(H), p2[mask]) - p1[mask]
        prepared.append({"i": i, "j": j, "pts1": p1, "pts2": p2, "mask": mask, "H": H,
                         "sq_h": float((w[1] > 0) * np.sum(fwd ** 2) + (w[0] > 0) * np.sum(bwd ** 2)),
                         "halves": int(mask.sum()) * ((w[1] > 0) + (w[0] > 0)), "n": int(mask.sum()),
                         "noise": (float(w[0]), float(w[1]))})
    return prepared


def magnification(H, center) -> float:
    """``|det|`` of the Jacobian of the homography ``H`` at the pixel ``center`` (2,): above 1 when H's target image
    is the zoomed-in one (areas grow by this factor from image 1 to image 2)."""
    x = np.array([center[0], center[1], 1.0])
    p = H @ x
    jac = (H[:2, :2] - np.outer(p[:2] / p[2], H[2, :2])) / p[2]
    return float(abs(np.linalg.det(jac)))


def zoom_homography(p1, p2, c1, c2, source=None):
    """MAGSAC homography (image 1 to image 2) and inliers, with the threshold applied in the zoomed-out image,
    and the parallax check (the camera moved) in the same direction; ``c1``, ``c2`` the principal points.

    A robust threshold in pixels of the zoomed-in image would cut the tails of the noise (the transfer magnifies
    image 1's noise by the zoom ratio) and bias the residuals and standard errors: when image 2 is magnified
    relative to image 1 (:func:`magnification` above 1), the homography is found from image 2 to image 1 and
    inverted.
    """
    H, mask, _ = robust_homography(p1, p2, c1, source=source)
    if magnification(H, c1) <= 1.0:
        check_parallax(p1, p2, H, mask, c1, source=source)
        return H, mask
    Hb, mask, _ = robust_homography(p2, p1, c2, source=source)
    check_parallax(p2, p1, Hb, mask, c2, source=source)
    H = np.linalg.inv(Hb)
    return H / np.cbrt(np.linalg.det(H)), mask


_zoom_homography = zoom_homography  # the name ptzcal.selfcal imports


def focals_by_search(H, center_i, center_j, scale_px: float, n: int = 81) -> tuple[float, float]:
    """Focal lengths ``(f_i, f_j)`` of H minimising the non-orthogonality ``|M M^T - I|_F`` of
    ``M = K_j^-1 H K_i`` (scaled to det 1), over a log grid from 0.1 to 100 times ``scale_px`` and a refined grid
    around the best cell. A start when the closed form is too noisy (small rotations, long focal lengths)."""
    ci, cj = np.asarray(center_i, dtype=np.float64), np.asarray(center_j, dtype=np.float64)
    Hc = np.array([[1.0, 0, -cj[0]], [0, 1, -cj[1]], [0, 0, 1]]) @ H @ np.array([[1.0, 0, ci[0]], [0, 1, ci[1]],
                                                                                [0, 0, 1]])
    lo_i = lo_j = np.log(0.1 * scale_px)
    hi_i = hi_j = np.log(100.0 * scale_px)
    best = (0.0, 0.0)
    for _ in range(3):  # a coarse grid, then two finer grids around the best cell
        gi, gj = np.exp(np.linspace(lo_i, hi_i, n)), np.exp(np.linspace(lo_j, hi_j, n))
        M = np.broadcast_to(Hc, (n, n, 3, 3)).copy()                  # M = K_j^-1 Hc K_i entrywise:
        M[..., :, :2] *= gi[:, None, None, None]                      # columns 0, 1 times f_i
        M[..., :2, :] /= gj[None, :, None, None]                      # rows 0, 1 divided by f_j
        det = np.linalg.det(M)
        M = M / np.cbrt(np.where(det == 0, 1e-300, det))[..., None, None]
        err = np.sum((M @ np.swapaxes(M, -1, -2) - np.eye(3)) ** 2, axis=(-1, -2))
        a, b = np.unravel_index(np.nanargmin(err), err.shape)
        best = (float(gi[a]), float(gj[b]))
        si, sj = (hi_i - lo_i) / (n - 1), (hi_j - lo_j) / (n - 1)
        lo_i, hi_i = np.log(best[0]) - 2 * si, np.log(best[0]) + 2 * si
        lo_j, hi_j = np.log(best[1]) - 2 * sj, np.log(best[1]) + 2 * sj
    return best


def _initial_focals(prepared, centers, n_images: int, source) -> np.ndarray:
    """Per image: the median of the closed-form focal lengths of every pair it is in (a grid search on the
    orthogonality of ``K_j^-1 H K_i`` where the closed form gives no positive solution)."""
    votes: list[list[float]] = [[] for _ in range(n_images)]
    scale = float(np.max(np.abs(centers))) + 1.0
    for p in prepared:
        try:
            fi, fj = focals_from_homography(p["H"], centers[p["i"]], centers[p["j"]])
        except EstimationError:
            fi, fj = focals_by_search(p["H"], centers[p["i"]], centers[p["j"]], scale)
        votes[p["i"]].append(fi)
        votes[p["j"]].append(fj)
    missing = [k + 1 for k in range(n_images) if not votes[k]]
    if missing:
        raise DegenerateDataError(
            f"no closed-form focal length for image(s) {', '.join(map(str, missing))}: the rotation is too small or "
            "about the optical axis only, so a focal length per image is not determined (give the focal lengths, or "
            "turn the camera further)", source=source)
    return np.array([np.median(v) for v in votes])


def _initial_rotations(prepared, Ks, n_images: int, source) -> np.ndarray:
    """R_0k for every image: nearest rotation to K_j^-1 H K_i per pair, chained from image 0."""
    return chain_rotations({(p["i"], p["j"]): nearest_rotation(np.linalg.inv(Ks[p["j"]]) @ p["H"] @ Ks[p["i"]])
                            for p in prepared}, n_images, source)


class _Problem:
    """The stacked symmetric transfer residuals of every inlier of every pair, vectorized over points."""

    def __init__(self, prepared, centers, model, tilt1, n_images, focals_known):
        self.model, self.tilt1, self.n = model, tilt1, n_images
        self.centers = centers
        self.focals_known = focals_known
        self.X1 = np.concatenate([p["pts1"][p["mask"]] for p in prepared])
        self.X2 = np.concatenate([p["pts2"][p["mask"]] for p in prepared])
        counts = [p["n"] for p in prepared]
        self.pi = np.repeat([p["i"] for p in prepared], counts)
        self.pj = np.repeat([p["j"] for p in prepared], counts)
        self.noise = np.repeat([p["noise"] for p in prepared], counts, axis=0)    # (N, 2) variance shares
        self.pair = np.repeat(np.arange(len(prepared)), counts)
        # the residuals used per match (x, y forward in image j, then backward in image i): when one image's
        # points are exact, the residual in that image only repeats the other's error (-D e): dropped
        self.rows = np.ones((len(self.X1), 4))
        self.rows[self.noise[:, 0] == 0, 2:] = 0.0
        self.rows[self.noise[:, 1] == 0, :2] = 0.0
        self.n_rot = _NPAR[model] * (n_images - 1)

    def Ks(self, x) -> np.ndarray:
        f = self.focals_known if self.focals_known is not None else x[self.n_rot:]
        K = np.zeros((self.n, 3, 3))
        K[:, 0, 0] = K[:, 1, 1] = f
        K[:, :2, 2] = self.centers
        K[:, 2, 2] = 1.0
        return K

    def homographies(self, x) -> np.ndarray:
        psi, tau, rho = _angles_from_params(x[:self.n_rot], self.model, self.tilt1, self.n)
        B = _bases(psi, tau, rho)
        K = self.Ks(x)
        Kinv = np.linalg.inv(K)
        return K[:, None] @ np.swapaxes(B, 1, 2)[:, None] @ B[None] @ Kinv[None]  # [j, i]: image i to image j

    def residuals(self, x, sel=slice(None)) -> np.ndarray:
        H = self.homographies(x)
        Hij = H[self.pj[sel], self.pi[sel]]
        Hji = H[self.pi[sel], self.pj[sel]]
        fwd = transfer(Hij, self.X1[sel]) - self.X2[sel]
        bwd = transfer(Hji, self.X2[sel]) - self.X1[sel]
        return (np.concatenate([fwd, bwd], axis=1) * self.rows[sel]).ravel()


def fit_zoom_rotations(pairs, n_images: int, centers, *, model: str = "pan-tilt", tilt1: float = 0.0,
                       focals_px=None, noise=None, systematic_px: float = 0.0,
                       source: str | None = None) -> ZoomRotationFit:
    """Rotations and a focal length per image from matched ideal pixels of a turning, zooming camera.

    ``pairs``: list of ``(i, j, pts_i, pts_j)`` with ``0 <= i < j < n_images`` and pixels (N, 2) already free of
    distortion (:func:`undistort_to_pinhole`); ``centers`` (n_images, 2): the principal point of every image;
    ``model``: ``pan`` / ``pan-tilt`` / ``full`` (angles relative to image 0, whose absolute tilt is ``tilt1``,
    radians); ``focals_px`` (n_images,): known focal lengths (then only the rotations are fitted), or None to
    estimate them; ``noise``: per pair the shares ``(w_i, w_j)`` of the pixel noise variance in image i and in
    image j (default ``(1, 1)``: detector matches, equal noise in both; ``(0, 1)``: image i's points are exact,
    as the corners Lucas-Kanade tracks from image i, and the whole error lies in image j), used by the standard
    errors (the residual in an exact image is dropped: the fit is then one-sided, maximum likelihood);
    ``systematic_px``: RMS of a smooth systematic error field in each image of each pair, a floor of the standard
    errors that does not average down with more matches (0: none). Returns a :class:`ZoomRotationFit`.
    EstimationError when the rotation model does not explain the matches (the camera moved), DegenerateDataError
    when the focal lengths are not determined; a PtzcalWarning when an estimated focal length's standard error
    exceeds ``FOCAL_WARN_RELATIVE_SE`` (the ratios ``focal_ratio`` are then the firmer result).
    """
    as_choice(model, MOTIONS, "model")
    centers = as_finite(centers, "principal points")
    if centers.shape != (n_images, 2):
        raise InputError(f"principal points must have shape ({n_images}, 2), got {centers.shape}")
    known = None
    if focals_px is not None:
        known = as_finite(focals_px, "focal lengths").ravel()
        if known.shape != (n_images,) or not np.all(known > 0):
            raise InputError(f"focal lengths must be {n_images} positive numbers (px), got {focals_px!r}")
    prepared = _prepare_pairs(pairs, centers, source, noise)
    f0 = known if known is not None else _initial_focals(prepared, centers, n_images, source)
    prob = _Problem(prepared, centers, model, float(tilt1), n_images, known)
    prob.systematic_px = float(systematic_px)
    K0 = prob.Ks(np.concatenate([np.zeros(prob.n_rot), f0]))
    R0 = _initial_rotations(prepared, K0, n_images, source)
    theta0 = np.array([head_angles_from_rotation(R, float(tilt1)) for R in R0[1:]])[:, :_NPAR[model]].ravel()
    x0 = theta0 if known is not None else np.concatenate([theta0, f0])
    x, keep, polish = _solve(prob, x0, source)
    return _result(prob, prepared, x, keep, polish, source)


def _solve(prob: _Problem, x0, source):
    """Soft-L1 fit, then a trimmed linear polish (residual vectors beyond 3 robust sigma dropped)."""
    from scipy.optimize import least_squares

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        r0 = prob.residuals(x0)
        if not np.all(np.isfinite(r0)):
            raise EstimationError("the initial rotation gives no finite prediction: the matches do not describe a "
                                  "rotation", source=source)
        robust = least_squares(prob.residuals, x0, loss="soft_l1", f_scale=LOSS_SCALE_PX, x_scale="jac",
                               method="trf")
        r = robust.fun.reshape(-1, 4)
        norm = np.sqrt(np.sum(r * r, axis=1) / 2)
        scale = max(1.4826 * np.median(norm), 0.05)
        keep = norm <= max(3.0 * scale, 2.0 * LOSS_SCALE_PX)
        if keep.sum() < max(MIN_MATCHES, x0.size + 2):
            keep = np.ones(len(norm), bool)
        polish = least_squares(prob.residuals, robust.x, kwargs={"sel": keep}, x_scale="jac", method="lm")
    if not np.all(np.isfinite(polish.x)):
        raise EstimationError("the zoom-aware rotation fit diverged (non-finite parameters)", source=source)
    if prob.focals_known is None and not np.all(polish.x[prob.n_rot:] > 0):
        raise EstimationError("a focal length estimate went to zero or below: the matches are not those of a camera "
                              "turning about its centre", source=source)
    return polish.x, keep, polish


def _result(prob: _Problem, prepared, x, keep, polish, source) -> ZoomRotationFit:
    """Pure-rotation check, standard errors and the result object."""
    all_r = prob.residuals(x).reshape(-1, 4)
    halves = sum(p["halves"] for p in prepared)                  # residual vectors used (2 per match, or 1)
    rms = float(np.sqrt(np.sum(all_r ** 2) / halves))
    rms_h = float(np.sqrt(sum(p["sq_h"] for p in prepared) / halves))
    limit = PURE_ROTATION_FACTOR * rms_h + PURE_ROTATION_SLACK_PX
    if rms > limit:
        hint = "" if prob.model == "full" else f" (or the camera rolled: the {prob.model} model has no roll)"
        raise EstimationError(f"rotation model with a focal length per image leaves {rms:.1f} px RMS (a free "
                              f"homography leaves {rms_h:.1f} px): the camera moved, or the scene is too close{hint}",
                              source=source)
    if rms > MISFIT_FACTOR * rms_h + MISFIT_SLACK_PX:
        where = f"{source}: " if source else ""
        warnings.warn(f"{where}the rotation model leaves {rms:.3f} px RMS where a free homography leaves "
                      f"{rms_h:.3f} px: something it assumes is off by more than the matches' noise (the principal "
                      "points, the image centres unless given; lens distortion; a roll: --motion full), and the "
                      "standard errors do not include it: give the camera's principal points and distortion "
                      "(--intrinsics MODEL --zoom Z1,Z2)", PtzcalWarning, stacklevel=3)
    cov, noise_cov = _covariance(polish, prob, x, keep, source)
    se = np.sqrt(np.diag(cov))
    psi, tau, rho = _angles_from_params(x[:prob.n_rot], prob.model, prob.tilt1, prob.n)
    B = _bases(psi, tau, rho)
    R0k = np.swapaxes(B, 1, 2) @ B[0]
    f = prob.Ks(x)[:, 0, 0]
    k = _NPAR[prob.model]
    ratio, ratio_se = _focal_ratios(cov, f, prob.n_rot, prob.focals_known is None)
    images = []
    for m in range(prob.n):
        s = se[(m - 1) * k:m * k] if m else np.zeros(k)
        fse = float(se[prob.n_rot + m]) if prob.focals_known is None else None
        images.append(ZoomImage(m, float(psi[m]), float(tau[m] - prob.tilt1), float(rho[m]), R0k[m], float(s[0]),
                                float(s[1]) if k > 1 else None, float(s[2]) if k > 2 else None, focal_px=float(f[m]),
                                focal_se=fse, focal_ratio=float(ratio[m]), focal_ratio_se=ratio_se[m]))
    if prob.focals_known is None:
        _warn_if_loose(images, source)
    counts = [p["n"] for p in prepared]
    return ZoomRotationFit(model=prob.model, tilt1=prob.tilt1, images=images, centers=prob.centers,
                           focal_estimated=prob.focals_known is None,
                           matches=int(sum(len(p["pts1"]) for p in prepared)), inliers=int(sum(counts)), rms_px=rms,
                           homography_rms_px=rms_h, covariance=cov, noise_covariance=noise_cov, pairs=prepared,
                           residuals=np.split(all_r, np.cumsum(counts)[:-1]))


def _focal_ratios(cov, f, n_rot: int, estimated: bool):
    """``f_k / f_0`` per image and its standard error (first order: ``var(log r) = var(log f_k) + var(log f_0) -
    2 cov(log f_k, log f_0)``; None for image 0 and for known focal lengths)."""
    ratio = f / f[0]
    if not estimated:
        return ratio, [None] * len(f)
    c = cov[n_rot:, n_rot:] / np.outer(f, f)                       # covariance of log f
    var = np.diag(c) + c[0, 0] - 2 * c[:, 0]
    return ratio, [None] + [float(ratio[m] * np.sqrt(max(var[m], 0.0))) for m in range(1, len(f))]


def _warn_if_loose(images, source) -> None:
    """PtzcalWarning when an estimated focal length's standard error exceeds ``FOCAL_WARN_RELATIVE_SE``: at a narrow
    field of view one pair pins the zoom ratio far better than the focal lengths themselves."""
    loose = [im for im in images if im.focal_se > FOCAL_WARN_RELATIVE_SE * im.focal_px]
    if not loose:
        return
    im = max(loose, key=lambda m: m.focal_se / m.focal_px)
    last = images[-1]
    where = f"{source}: " if source else ""
    warnings.warn(f"{where}the focal length of image {im.index + 1} is only determined to "
                  f"{100 * im.focal_se / im.focal_px:.2g} % ({im.focal_px:.0f} +- {im.focal_se:.0f} px), the zoom "
                  f"ratio far better (f{last.index + 1}/f1 = {last.focal_ratio:.6f} +- {last.focal_ratio_se:.2g}): "
                  "at a narrow field of view (or a small turn) one pair does not pin the focal lengths themselves; use "
                  "focal_ratio, give one image's focal length (a model file: --intrinsics MODEL --zoom Z1,Z2), or add "
                  "a pair at a wider zoom", PtzcalWarning, stacklevel=4)


def _transfer_jacobian(H, pts) -> np.ndarray:
    """d pi(H [x, 1]) / dx (n, 2, 2) for per-point homographies H (n, 3, 3) at pixels pts (n, 2)."""
    p = np.einsum("nij,nj->ni", H, np.column_stack([pts, np.ones(len(pts))]))
    proj = p[:, :2] / p[:, 2:]
    return (H[:, :2, :2] - proj[:, :, None] * H[:, 2:3, :2]) / p[:, 2, None, None]


def _systematic_and_clustered(cov, J, r, prob: _Problem, sel) -> np.ndarray:
    """``cov`` plus the floor of a smooth systematic error field of ``prob.systematic_px`` RMS in every image of every
    pair (:func:`ptzcal.geometry.rotation_fit.systematic_covariance`: it does not average down with more matches),
    each variance then raised to its cluster-robust value over ``COVERAGE_GRID`` x ``COVERAGE_GRID`` cells of each
    image when larger (:func:`ptzcal.geometry.rotation_fit.cluster_robust_covariance`), as the single-focal fit.

    ``J`` (4n, p), ``r`` (4n,): the polished fit's Jacobian and residuals of the matches ``sel`` (n,), four rows
    each (forward in image j, then backward in image i); the rows of a dropped residual are zero."""
    n = len(sel)
    pts = np.stack([prob.X2[sel], prob.X1[sel]], axis=1).reshape(2 * n, 2)   # where each residual half is measured
    used = prob.rows[sel][:, ::2].ravel() > 0
    labels = (2 * prob.pair[sel][:, None] + np.arange(2)).ravel()[used]      # one field per pair and image
    Jp = J.reshape(2 * n, 2, -1)[used].reshape(-1, J.shape[1])
    rp = r.reshape(2 * n, 2)[used].ravel()
    pts = pts[used]
    if prob.systematic_px > 0:
        cov = cov + systematic_covariance(Jp, pts, labels, prob.systematic_px)
    cells = np.zeros(len(pts), np.intp)
    for lab in np.unique(labels):  # a few pairs and images, not points
        m = labels == lab
        lo, hi = pts[m].min(0), pts[m].max(0)
        ij = np.minimum((COVERAGE_GRID * (pts[m] - lo) / np.maximum(hi - lo, 1e-9)).astype(np.intp), COVERAGE_GRID - 1)
        cells[m] = lab * COVERAGE_GRID ** 2 + ij[:, 0] * COVERAGE_GRID + ij[:, 1]
    clustered = cluster_robust_covariance(Jp, rp, cells)
    factor = np.sqrt(np.maximum(1.0, np.diag(clustered) / np.maximum(np.diag(cov), 1e-300)))
    return cov * np.outer(factor, factor)


def _covariance(polish, prob: _Problem, x, keep, source) -> tuple[np.ndarray, np.ndarray]:
    """Covariance of the polished parameters, first order, for independent noise of equal sigma on every matched
    pixel of both images. The symmetric residuals of one match ``r = [x_j - pi(H x_i), x_i - pi(H^-1 x_j)]``
    share the same noise, so their covariance is ``sigma^2 G G^T`` with ``G = [[-D_ij, I], [I, -D_ji]]`` (D the
    transfer Jacobians) and ``cov = (J^T J)^-1 (J^T Sigma J) (J^T J)^-1`` (sandwich); sigma^2 from the residuals
    (``sum |r|^2 / sum tr(G G^T)``, corrected for the degrees of freedom). Returns ``(covariance, noise
    covariance)``: the second for that independent noise only, the first with the systematic floor and the
    cluster-robust raise (:func:`_systematic_and_clustered`). DegenerateDataError when the focal lengths are
    undetermined.
    """
    J = polish.jac
    if not np.all(np.isfinite(J)):
        raise DegenerateDataError("the zoom-aware fit's Jacobian is not finite", source=source)
    H = prob.homographies(x)
    sel = np.flatnonzero(keep)
    Dij = _transfer_jacobian(H[prob.pj[sel], prob.pi[sel]], prob.X1[sel])
    Dji = _transfer_jacobian(H[prob.pi[sel], prob.pj[sel]], prob.X2[sel])
    n = len(sel)
    G = np.zeros((n, 4, 4))
    G[:, :2, :2], G[:, :2, 2:], G[:, 2:, :2], G[:, 2:, 2:] = -Dij, np.eye(2), np.eye(2), -Dji
    w = np.repeat(prob.noise[sel], 2, axis=1)                     # (n, 4): variance share of x_i, y_i, x_j, y_j
    G[:, :, :2] *= np.sqrt(w[:, None, :2])
    G[:, :, 2:] *= np.sqrt(w[:, None, 2:])
    S = G @ np.swapaxes(G, 1, 2)                                   # (n, 4, 4) per-match residual covariance / sigma^2
    S *= prob.rows[sel][:, :, None] * prob.rows[sel][:, None, :]   # of the residuals used
    r = polish.fun
    n_noise = 2.0 * np.count_nonzero(prob.noise[sel])             # noise components: 4 per match, 2 if one is exact
    dof_factor = max(1.0 - x.size / n_noise, 1e-3)                # x.size parameters fitted
    sigma2 = float(r @ r) / max(float(np.trace(S, axis1=1, axis2=2).sum()) * dof_factor, 1e-300)
    scale = np.linalg.norm(J, axis=0)
    scale = np.where(scale == 0, 1.0, scale)
    Js = J / scale
    sv = np.linalg.svd(Js, compute_uv=False)
    if sv[-1] < 1e-8 * sv[0]:
        raise DegenerateDataError("the matches do not determine the rotation and focal lengths (a rotation about the "
                                  "optical axis only, or too small)", source=source)
    bread = np.linalg.inv(Js.T @ Js)
    Jb = Js.reshape(n, 4, -1)
    meat = np.einsum("nap,nab,nbq->pq", Jb, S, Jb)
    noise_cov = sigma2 * (bread @ meat @ bread) / np.outer(scale, scale)
    cov = _systematic_and_clustered(noise_cov, J, r, prob, sel)
    if prob.focals_known is None:
        f = x[prob.n_rot:]
        fse = np.sqrt(np.diag(cov)[prob.n_rot:])
        bad = np.flatnonzero(fse > MAX_FOCAL_RELATIVE_SE * f)
        if bad.size:
            k = int(bad[0])
            raise DegenerateDataError(
                f"the focal length of image {k + 1} is not determined (f = {f[k]:.0f} +- {fse[k]:.0f} px): the "
                "rotation is too small; give the focal lengths (--intrinsics with --zoom Z1,Z2) or turn further",
                source=source)
    return cov, noise_cov
