"""The zoom ratio of a preset: the rotation between two frames and the second frame's focal length relative to the
first's, with the first frame's intrinsics known (``ptzcal fleet check``, docs/fleet.md "Zoom").

Model: ``x_2 ~ K(s) R12 K^-1 x_1`` with ``K`` the known (reference) camera matrix, ``K(s)`` the same camera with
both focal lengths multiplied by the zoom ratio ``s = f_current / f_reference`` (principal point unchanged) and
``R12 = B2^T B1`` the head rotation of :mod:`ptzcal.geometry.rotation_fit` (pan ψ, tilt change τ - τ1 and, for
the ``full`` motion, roll ρ; first tilt ``tilt1``). One parameter more than the fixed-focal rotation fit.

Why this is well posed when a fit of both focal lengths is not: with both free, a small rotation fixes the
focal lengths only through the perspective terms of the homography, which vanish with the angle (the
closed form of :func:`ptzcal.geometry.zoom_pair.focals_from_homography` has no solution at a drift of a tenth
of a degree). The *ratio* is the magnification of the image about the principal point, a first-order effect
seen at every match whatever the angle: a change of 1 % moves a pixel 300 px from the centre by 3 px. It is
also nearly independent of the reference focal length: with ``K`` 10 % wrong the ratio comes out the same to
first order in the angle (tested); the angles scale with the focal length as in any fixed-focal fit. The
principal point must be right: a zoom about a centre ``d`` px away from the assumed one shifts the image by
``(s - 1) d``, read as a rotation of ``(s - 1) d / f`` radians.

Steps: the pair's robust homography inliers (a :class:`ptzcal.geometry.rotation_fit.MatchedPair` from
:func:`ptzcal.geometry.rotation_fit.prepare_pairs`, ideal pinhole pixels), an initial ratio from the homography's
area magnification at the principal point and the nearest rotation to ``K(s)^-1 H K``, a soft-L1
Levenberg-Marquardt fit of the one-sided reprojection error and its trimmed linear polish, the pure-rotation
check (RMS at most ``1.5 rms_h + 1`` px, as for ``pan``), standard errors as for the rotation fit (independent
noise, the systematic floor of :func:`ptzcal.geometry.rotation_fit.systematic_covariance`, raised to the
cluster-robust value over image cells when larger).

Example
-------
>>> import numpy as np
>>> from ptzcal.geometry.camera import Intrinsics
>>> from ptzcal.geometry.homography import rotation_homography, transfer
>>> from ptzcal.geometry.rotation_fit import prepare_pairs, rotation_from_params
>>> cam = Intrinsics.from_focal(700.0, 640, 480)
>>> K2 = cam.replace(fx=714.0, fy=714.0).K  # zoomed in by 2 %
>>> x1 = np.random.default_rng(0).uniform([0, 0], [640, 480], (300, 2))
>>> x2 = transfer(rotation_homography(cam.K, rotation_from_params([0.01, -0.005], "pan-tilt", 0.0), K2), x1)
>>> fit = fit_zoom_ratio(prepare_pairs([(0, 1, x1, x2)], cam)[0], cam)
>>> round(fit.ratio, 9), round(float(np.degrees(fit.pan)), 6) == round(float(np.degrees(0.01)), 6)
(1.02, True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DegenerateDataError, EstimationError, InputError
from .camera import Intrinsics
from .homography import error_cells, inlier_coverage, transfer
from .rotation_fit import (
    LOSS_SCALE_PX,
    MIN_MATCHES,
    MOTIONS,
    SYSTEMATIC_PX,
    MatchedPair,
    cluster_robust_covariance,
    head_angles_from_rotation,
    rotation_from_params,
    systematic_covariance,
)
from .rotations import AngleDegrees, nearest_rotation
from .validate import as_choice

_NPAR = {"pan": 1, "pan-tilt": 2, "full": 3}
#: a ratio whose standard error is beyond this is not determined by the matches (reported as such, not as a value):
#: known no better than +-0.2 %, it cannot tell the zoom change of a slipped lens (0.5 to a few per cent) from none
MAX_RATIO_SE = 0.002


@dataclass
class ZoomRatioFit(AngleDegrees):
    """Rotation (radians, second frame relative to the first) and zoom ratio ``f_2 / f_1`` with standard errors.

    ``pan``, ``tilt`` (change from ``tilt1``), ``roll`` (``full`` motion, else 0) and their ``*_se``;
    ``ratio``, ``ratio_se``; ``inliers`` the matches fitted; ``rms_px`` the RMS reprojection error over the
    homography's inliers, ``homography_rms_px`` that of the free homography; ``coverage`` the inliers' share of
    the image's cells and area (``cells_fraction``, ``hull_fraction``); ``standard_error_factor`` the largest
    factor by which the cluster-robust errors raised a standard error.
    """

    motion: str
    tilt1: float
    pan: float
    tilt: float
    roll: float
    ratio: float
    pan_se: float
    tilt_se: float | None
    roll_se: float | None
    ratio_se: float
    inliers: int
    rms_px: float
    homography_rms_px: float
    coverage: dict
    standard_error_factor: float = 1.0

    @property
    def determined(self) -> bool:
        """Whether the matches determine the ratio (its standard error at most :data:`MAX_RATIO_SE`)."""
        return self.ratio_se <= MAX_RATIO_SE


class _Problem:
    """Residuals ``π(K(s) R12 K^-1 x_1) - x_2`` (u, v interleaved) of the inliers; parameters: angles, then s."""

    def __init__(self, pair: MatchedPair, intrinsics: Intrinsics, motion: str, tilt1: float):
        self.x1, self.x2 = pair.inliers_i, pair.inliers_j
        self.K = intrinsics.K
        self.K_inv = np.linalg.inv(self.K)
        self.motion, self.tilt1, self.k = motion, tilt1, _NPAR[motion]

    def K_at(self, s: float) -> np.ndarray:
        K = self.K.copy()
        K[0, :2] *= s
        K[1, 1] *= s
        return K

    def homography(self, x) -> np.ndarray:
        return self.K_at(x[self.k]) @ rotation_from_params(x[:self.k], self.motion, self.tilt1) @ self.K_inv

    def residuals(self, x, sel=slice(None)) -> np.ndarray:
        return (transfer(self.homography(x), self.x1[sel]) - self.x2[sel]).ravel()


def fit_zoom_ratio(pair: MatchedPair, intrinsics: Intrinsics, *, motion: str = "pan-tilt", tilt1: float = 0.0,
                   systematic_px: float = SYSTEMATIC_PX, source: str | None = None) -> ZoomRatioFit:
    """Rotation and zoom ratio of one pair whose first frame has the known pinhole ``intrinsics`` (module docstring).

    ``pair``: the checked matches and robust homography of :func:`ptzcal.geometry.rotation_fit.prepare_pairs`
    (ideal pinhole pixels: undistorted with ``intrinsics`` when it has distortion, whose coefficients are then taken
    to hold at both zooms, a good approximation for a zoom change of a few per cent); ``motion``: ``pan`` /
    ``pan-tilt`` / ``full``; ``tilt1``: absolute tilt of the first frame (radians). Returns a
    :class:`ZoomRatioFit`. EstimationError when the rotation-and-zoom model does not explain the matches (the
    camera moved), DegenerateDataError when the matches do not determine the parameters.
    """
    as_choice(motion, MOTIONS, "motion")
    if not isinstance(pair, MatchedPair):
        raise InputError(f"pair must be a MatchedPair (rotation_fit.prepare_pairs), got {type(pair).__name__}")
    if not isinstance(intrinsics, Intrinsics):
        raise InputError(f"intrinsics must be an Intrinsics, got {type(intrinsics).__name__}")
    if pair.n_inliers < MIN_MATCHES:
        raise EstimationError(f"too few inliers for a zoom ratio: {pair.n_inliers} (need {MIN_MATCHES})", source=source)
    prob = _Problem(pair, intrinsics, motion, float(tilt1))
    x, J, r, keep = _solve(prob, _initial_guess(prob, pair.homography, intrinsics), source)
    rms, rms_h = _check_pure_rotation(prob, x, pair, source)
    cov, factor = _covariance(prob, J, r, keep, systematic_px, intrinsics.image_size, source)
    se = np.sqrt(np.diag(cov))
    k = prob.k
    psi, dtau, rho = (list(x[:k]) + [0.0, 0.0])[:3]
    size = intrinsics.image_size
    cells, hull = inlier_coverage(pair.inliers_i, size) if size is not None else (float("nan"), float("nan"))
    return ZoomRatioFit(motion=motion, tilt1=float(tilt1), pan=float(psi), tilt=float(dtau), roll=float(rho),
                        ratio=float(x[k]), pan_se=float(se[0]), tilt_se=float(se[1]) if k > 1 else None,
                        roll_se=float(se[2]) if k > 2 else None, ratio_se=float(se[k]), inliers=int(keep.sum()),
                        rms_px=rms, homography_rms_px=rms_h,
                        coverage={"cells_fraction": float(cells), "hull_fraction": float(hull)},
                        standard_error_factor=float(factor.max()))


def _initial_guess(prob: _Problem, H, intrinsics: Intrinsics) -> np.ndarray:
    """s from the area magnification ``|det dH/dx|`` at the principal point (s^2 for a small rotation), the
    angles from the nearest rotation to ``K(s)^-1 H K``."""
    c = np.array([intrinsics.ox, intrinsics.oy, 1.0])
    p = H @ c
    jac = (H[:2, :2] - np.outer(p[:2] / p[2], H[2, :2])) / p[2]
    s0 = float(np.sqrt(abs(np.linalg.det(jac))))
    if not (np.isfinite(s0) and s0 > 0):
        s0 = 1.0
    R0 = nearest_rotation(np.linalg.inv(prob.K_at(s0)) @ H @ prob.K)
    theta0 = np.asarray(head_angles_from_rotation(R0, prob.tilt1))[:prob.k]
    return np.concatenate([theta0, [s0]])


def _solve(prob: _Problem, x0, source):
    """Soft-L1 fit, then a linear polish without the matches beyond 3 robust sigma (as the rotation fit)."""
    from .small_lsq import least_squares

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        if not np.all(np.isfinite(prob.residuals(x0))):
            raise EstimationError("the initial rotation and zoom give no finite prediction: the matches do not "
                                  "describe a rotation", source=source)
        robust = least_squares(prob.residuals, x0, loss="soft_l1", f_scale=LOSS_SCALE_PX)
        r = robust.fun.reshape(-1, 2)
        norm = np.hypot(r[:, 0], r[:, 1])
        keep = norm <= max(3.0 * max(1.4826 * np.median(norm), 0.05), 2.0 * LOSS_SCALE_PX)
        if keep.sum() < max(MIN_MATCHES, x0.size + 2):
            keep = np.ones(len(norm), bool)
        polish = least_squares(prob.residuals, robust.x, kwargs={"sel": keep})
    x = polish.x
    if not np.all(np.isfinite(x)) or not x[prob.k] > 0:
        raise EstimationError("the rotation-and-zoom fit diverged: the matches are not those of a camera turning "
                              "about its centre", source=source)
    return x, polish.jac, polish.fun, keep


def _check_pure_rotation(prob: _Problem, x, pair: MatchedPair, source) -> tuple[float, float]:
    r = prob.residuals(x).reshape(-1, 2)
    rms = float(np.sqrt(np.mean(np.sum(r * r, axis=1))))
    rms_h = float(pair.homography_rms_px)
    if not rms <= 1.5 * rms_h + 1.0:
        raise EstimationError(f"rotation-and-zoom model leaves {rms:.1f} px RMS (a free homography leaves "
                              f"{rms_h:.1f} px): the camera moved, or the scene is too close", source=source)
    return rms, rms_h


def _covariance(prob: _Problem, J, r, keep, systematic_px: float, image_size, source):
    """``sigma^2 (J^T J)^-1`` plus the systematic floor, each variance raised to its cluster-robust value over the
    image cells when larger; returns the covariance and each standard error's factor."""
    scale = np.linalg.norm(J, axis=0)
    scale = np.where(scale == 0, 1.0, scale)
    Js = J / scale
    if not np.all(np.isfinite(Js)):
        raise EstimationError("the rotation-and-zoom fit's Jacobian is not finite", source=source)
    sv = np.linalg.svd(Js, compute_uv=False)
    if sv[-1] < 1e-8 * sv[0]:
        raise DegenerateDataError("the matches do not determine the rotation and the zoom ratio", source=source)
    sigma2 = float(r @ r) / max(J.shape[0] - J.shape[1], 1)
    cov = np.linalg.inv(Js.T @ Js) / np.outer(scale, scale) * sigma2
    x1 = prob.x1[keep]
    if systematic_px > 0:
        cov = cov + systematic_covariance(J, prob.x2[keep], np.zeros(len(x1), np.intp), systematic_px)
    robust = np.diag(cluster_robust_covariance(J, r, error_cells(x1, image_size)))
    factor = np.sqrt(np.maximum(1.0, robust / np.maximum(np.diag(cov), 1e-300)))
    return cov * np.outer(factor, factor), factor


__all__ = ["MAX_RATIO_SE", "ZoomRatioFit", "fit_zoom_ratio"]
