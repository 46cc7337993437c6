"""Register a PTZ camera's mount from surveyed world points seen at known head poses (``ptzcal register``).

Observation i: head pose (pan_i, tilt_i), pixel u_i (N, 2), world point X_i (N, 3). Model (docs/conventions.md,
"The mount"): ``u_i = project(K_i, B(pan_i, tilt_i; δ, ρ)^T world_from_base^T (X_i - C))``, B the head's rotation
with its known errors (``head_errors`` = (δ, ρ), :mod:`ptzcal.geometry.head`; (0, 0) for the ideal head
``Ry(pan) Rx(tilt)``). The errors are given, not fitted: a selfcal fit measures them from the camera's images.

1. Closed-form start. Every pixel is a ray of the one optical centre in the base frame,
   ``d_i = B(pan_i, tilt_i; δ, ρ) K_i^-1 undistort(u_i)``: the observations at all poses are one wide-angle "virtual
   camera" at C with orientation world_from_base. The rays within 70 degrees of the densest direction are
   turned to a virtual optical axis and given to ``cv2.solvePnPRansac`` (SQPnP, identity K, the threshold in
   normalized units): C and world_from_base in closed form, with the mis-clicks out. With all observations at one
   pose this is ``cv2.solvePnP`` at that pose (world_from_base = world_from_camera B^-1).
2. Robust least squares (``scipy.optimize.least_squares``) over C and a small rotation of the base
   ``world_from_base exp([delta]x)``: a soft-L1 loss at the threshold, then inliers re-classified
   (|residual| <= threshold) and plain least squares on them (the maximum-likelihood estimate for Gaussian pixel
   noise), repeated until the inlier set is stable.
3. Covariance ``sigma^2 (J^T J)^-1`` at the solution, J the Jacobian of the inliers' residuals (px per m, per
   rad), sigma the pixel noise: given (``sigma_px``) or estimated ``sqrt(SSR / (2 n - 6))``. With the true sigma
   this is the Cramer-Rao bound; the tests check it against Monte Carlo.

Example
-------
>>> import numpy as np
>>> from ptzcal.geometry.camera import Intrinsics
>>> from ptzcal.geometry.world import Mount, aim_at_world, project
>>> cam = Intrinsics(fx=1200, fy=1200, ox=959.5, oy=539.5, image_width=1920, image_height=1080)
>>> truth = Mount.from_angles([2.0, -3.0, 8.0], np.radians(40), np.radians(1), np.radians(-0.5))
>>> X = np.array([[10.0, 20, 0], [30, 5, 0], [-5, 25, 1], [20, 40, 0], [15, 15, 3], [0, 30, 0]])
>>> pan, tilt = aim_at_world(truth, X)
>>> pan, tilt = np.repeat(pan, 6) + 0.02, np.repeat(tilt, 6) - 0.01   # each point seen at its own pose ...
>>> Xr = np.tile(X, (6, 1))                                             # ... and every point at every pose
>>> uv = project(cam, truth, pan, tilt, Xr).pixels
>>> keep = project(cam, truth, pan, tilt, Xr).in_view
>>> fit = fit_mount(cam, pan[keep], tilt[keep], uv[keep], Xr[keep])
>>> np.round(fit.mount.position, 6).tolist()
[2.0, -3.0, 8.0]
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import DegenerateDataError, EstimationError, InputError
from .aim import _camera, rays_from_pixels
from .head import base_from_camera_of
from .rotations import nearest_rotation, rotation_from_rotvec, rotvec_from_rotation
from .validate import as_finite, as_points, as_positive
from .world import Mount, project

#: default inlier threshold (pixels) for mis-clicks
DEFAULT_THRESHOLD_PX = 3.0

#: rays within this angle of the densest direction feed the closed-form start
_START_CONE = np.radians(70.0)

#: a residual for points behind the camera during the iterations (pixels)
_BEHIND_PX = 1e4


@dataclass(frozen=True)
class Cameras:
    """The intrinsics of each observation: ``cameras[group[i]]`` for observation i (one group without zoom)."""

    cameras: tuple
    group: np.ndarray

    @classmethod
    def single(cls, cam, n: int) -> Cameras:
        return cls(cameras=(_camera(cam),), group=np.zeros(n, dtype=np.intp))

    def subset(self, rows) -> Cameras:
        return Cameras(cameras=self.cameras, group=self.group[rows])


@dataclass(frozen=True)
class MountFit:
    """A registered mount and how well it fits.

    ``mount`` (with ``covariance`` and ``rms_px``); ``residuals_px`` (N, 2) of every observation (observed minus
    predicted, NaN behind the camera); ``inliers`` (N,) bool; ``rms_px`` over the inliers; ``sigma_px`` the pixel
    noise used for the covariance and whether it was ``sigma_estimated``.
    """

    mount: Mount
    residuals_px: np.ndarray
    inliers: np.ndarray
    rms_px: float
    sigma_px: float
    sigma_estimated: bool
    threshold_px: float

    @property
    def standard_errors(self) -> np.ndarray:
        """Standard errors (6,) of x, y, z (m) and the base's small rotation (rad)."""
        return np.sqrt(np.diag(self.mount.covariance))


def _check(pan, tilt, pixels, world):
    px = as_points(pixels, 2, "pixels")
    X = as_points(world, 3, "world points")
    n = len(px)
    if len(X) != n:
        raise InputError(f"pixels and world points must pair up, got {n} and {len(X)}")
    pan, tilt = (np.broadcast_to(as_finite(a, name), (n,)).astype(np.float64) for a, name in
                 ((pan, "pan"), (tilt, "tilt")))
    return pan, tilt, px, X


def _predict(cams: Cameras, mount: Mount, pan, tilt, X) -> np.ndarray:
    """Predicted pixels (N, 2) per observation (each with its own intrinsics); NaN behind the camera."""
    out = np.full((len(X), 2), np.nan)
    for g, cam in enumerate(cams.cameras):  # one pass per zoom value (a handful), not per point
        rows = cams.group == g
        if rows.any():
            out[rows] = project(cam, mount, pan[rows], tilt[rows], X[rows]).pixels
    return out


def _residuals(cams, mount, pan, tilt, px, X) -> np.ndarray:
    r = px - _predict(cams, mount, pan, tilt, X)
    return np.where(np.isfinite(r), r, _BEHIND_PX)


def _base_rays(cams: Cameras, pan, tilt, px, head_errors) -> np.ndarray:
    d = np.empty((len(px), 3))
    for g, cam in enumerate(cams.cameras):  # one pass per zoom value
        rows = cams.group == g
        if rows.any():
            d[rows] = rays_from_pixels(cam, px[rows])
    d = np.einsum("nij,nj->ni", base_from_camera_of(pan, tilt, head_errors), d)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _axis_to_z(m: np.ndarray) -> np.ndarray:
    """A rotation R_v with R_v m = [0, 0, 1] (m a unit vector)."""
    helper = np.array([1.0, 0, 0]) if abs(m[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, m)
    x /= np.linalg.norm(x)
    return np.vstack([x, np.cross(m, x), m])


def _start(cams, pan, tilt, px, X, threshold_px, seed: int, head_errors) -> Mount:
    """The closed-form start (module doc, step 1)."""
    import cv2

    d = _base_rays(cams, pan, tilt, px, head_errors)
    cand = d[np.linspace(0, len(d) - 1, min(len(d), 256)).astype(int)]
    counts = (cand @ d.T > np.cos(_START_CONE)).sum(axis=1)
    axis = cand[int(np.argmax(counts))]
    axis = d[d @ axis > np.cos(_START_CONE)].mean(axis=0)
    axis /= np.linalg.norm(axis)
    R_v = _axis_to_z(axis)
    dv = d @ R_v.T
    use = dv[:, 2] > np.cos(_START_CONE + np.radians(10))
    if use.sum() < 4:
        raise DegenerateDataError(f"register needs at least 4 observations within {np.degrees(_START_CONE):.0f} "
                                  f"degrees of one direction for its start, got {int(use.sum())}")
    norm = dv[use, :2] / dv[use, 2:3]
    f = max(abs(c.fx) for c in cams.cameras)
    cv2.setRNGSeed(seed)
    try:
        ok, rvec, tvec, _ = cv2.solvePnPRansac(X[use].reshape(-1, 1, 3), norm.reshape(-1, 1, 2), np.eye(3), None,
                                               iterationsCount=2000, reprojectionError=threshold_px / f,
                                               confidence=0.999, flags=cv2.SOLVEPNP_SQPNP)
    except cv2.error as exc:  # e.g. SQPnP's "point_coordinate_variance" assertion: the points do not spread
        raise DegenerateDataError("the observations do not fix the mount: the world points or their rays do not "
                                  f"spread out (OpenCV solvePnPRansac: {str(exc).strip().splitlines()[-1]})") from None
    if not ok:
        raise EstimationError("the closed-form start (solvePnPRansac over the observations' rays) found no "
                              "consistent mount: check that the pixels, poses and world points belong together")
    R_pnp = cv2.Rodrigues(rvec)[0]
    C = (-R_pnp.T @ tvec).ravel()
    return Mount(position=C, world_from_base=nearest_rotation(R_pnp.T @ R_v), head_errors=head_errors)


def _camera_coords(start: Mount, p, Bt, X):
    """(X_cam (n, 3), q (n, 3)) for the mount moved by p: q = world_from_base(p)^T (X - C(p))."""
    W = start.world_from_base @ rotation_from_rotvec(p[3:])
    q = (X - (start.position + p[:3])) @ W
    return np.einsum("nij,nj->ni", Bt, q), q


def _solve(cams, start: Mount, pan, tilt, px, X, loss: str, f_scale: float) -> Mount:
    """Least squares over p = (dC, delta) with the analytic Jacobian (delta taken as a right perturbation at
    the current p: exact at p = 0, and p stays small from the closed-form start)."""
    from scipy.optimize import least_squares

    dist = max(float(np.median(np.linalg.norm(X - start.position, axis=1))), 1e-9)
    x_scale = np.array([1.0, 1.0, 1.0, 1.0 / dist, 1.0 / dist, 1.0 / dist])  # a metre at the typical range
    Bt = np.swapaxes(base_from_camera_of(pan, tilt, start.head_errors), -1, -2)

    def fun(p):
        xc, _ = _camera_coords(start, p, Bt, X)
        return _pixel_residuals(cams, xc, px).ravel()

    def jac(p):
        return residual_jacobian(cams, start, p, Bt, X)

    res = least_squares(fun, np.zeros(6), jac=jac, loss=loss, f_scale=f_scale, x_scale=x_scale,
                        xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=100)
    if not np.isfinite(res.x).all():
        raise EstimationError("the mount's least squares diverged")
    return start.perturbed(res.x)


def residual_jacobian(cams, start: Mount, p, Bt, X) -> np.ndarray:
    """d (observed - predicted pixel) / d (dC, delta) (2 n, 6) at the mount ``start.perturbed(p)``, the small
    rotation delta taken on the right of its world_from_base; ``Bt`` (n, 3, 3) the head rotations transposed."""
    xc, q = _camera_coords(start, p, Bt, X)
    Jp = _pixel_jacobians(cams, xc)  # d pixel / d X_cam (n, 2, 3)
    Rcw = Bt @ (start.world_from_base @ rotation_from_rotvec(p[3:])).T
    dC = np.einsum("nij,njk->nik", Jp, Rcw)  # r = u - pixel, X_cam = Rcw (X - C): dr/dC = Jp Rcw
    qx = np.zeros((len(q), 3, 3))  # [q]x: X_cam(delta) = Bt (q + q x delta)
    qx[:, 0, 1], qx[:, 0, 2], qx[:, 1, 2] = -q[:, 2], q[:, 1], -q[:, 0]
    qx[:, 1, 0], qx[:, 2, 0], qx[:, 2, 1] = q[:, 2], -q[:, 1], q[:, 0]
    dd = -np.einsum("nij,njk,nkl->nil", Jp, Bt, qx)
    return np.concatenate([dC, dd], axis=2).reshape(-1, 6)


def _pixel_residuals(cams, xc, px) -> np.ndarray:
    """Observed minus predicted pixels (n, 2) of camera points; a large constant for points behind the camera."""
    from .aim import pixels_from_rays

    out = np.full(px.shape, _BEHIND_PX)
    front = xc[:, 2] > 1e-12
    for g, cam in enumerate(cams.cameras):  # one pass per zoom value
        rows = (cams.group == g) & front
        if rows.any():
            out[rows] = px[rows] - pixels_from_rays(cam, xc[rows])
    return out


def _pixel_jacobians(cams, xc) -> np.ndarray:
    from .world import _pixel_from_camera_jacobian

    J = np.zeros((len(xc), 2, 3))
    front = xc[:, 2] > 1e-12
    for g, cam in enumerate(cams.cameras):  # one pass per zoom value
        rows = (cams.group == g) & front
        if rows.any():
            J[rows] = _pixel_from_camera_jacobian(cam, xc[rows])
    return J


def _jacobian(cams, mount: Mount, pan, tilt, px, X) -> np.ndarray:
    """d residual / d (dx, dy, dz, delta) at the mount (2 n, 6), analytic (checked against central differences
    in the tests)."""
    Bt = np.swapaxes(base_from_camera_of(pan, tilt, mount.head_errors), -1, -2)
    return residual_jacobian(cams, mount, np.zeros(6), Bt, X)


def fit_mount(intrinsics, pan, tilt, pixels, world, *, threshold_px: float = DEFAULT_THRESHOLD_PX,
              sigma_px: float | None = None, seed: int = 0, cameras: Cameras | None = None,
              head_errors=(0.0, 0.0), head_error_sensitivity: bool = False) -> MountFit:
    """The mount from observations (module doc): pan, tilt (N,) radians, pixels (N, 2), world points (N, 3) m.

    ``intrinsics``: one :class:`Intrinsics` (or K) for all observations, or None with ``cameras`` (one per zoom
    value). ``threshold_px``: inlier threshold for mis-clicks. ``sigma_px``: the pixel noise if known (else
    estimated from the inliers). ``head_errors``: the head's (tilt-axis error, base roll) radians, known
    (:mod:`ptzcal.geometry.head`); the mount carries them. ``head_error_sensitivity``: also the mount's
    ``head_error_jacobian``, how this fit moves per radian of each head error (:func:`head_error_jacobian`).
    Raises DegenerateDataError when the observations do not fix the mount (fewer than 4 inliers, or a
    rank-deficient Jacobian: points on one ray, all at one pixel, ...).
    """
    pan, tilt, px, X = _check(pan, tilt, pixels, world)
    threshold_px = as_positive(threshold_px, "threshold", "pixels")
    cams = cameras if cameras is not None else Cameras.single(intrinsics, len(px))
    if len(px) < 4:
        raise DegenerateDataError(f"register needs at least 4 observations (6 unknowns, 2 per pixel), got {len(px)}")
    mount = _start(cams, pan, tilt, px, X, threshold_px, seed, tuple(map(float, head_errors)))
    inl = _inliers(cams, mount, pan, tilt, px, X, threshold_px * 3)
    mount = _solve(cams.subset(inl), mount, pan[inl], tilt[inl], px[inl], X[inl], "soft_l1", threshold_px)
    for _ in range(5):  # re-classify until the inlier set is stable (usually once)
        new = _inliers(cams, mount, pan, tilt, px, X, threshold_px)
        if new.sum() < 4:
            raise DegenerateDataError(f"only {int(new.sum())} of {len(px)} observations fit within {threshold_px:g} "
                                      "px: raise --threshold, or check the poses, pixels and world points")
        mount = _solve(cams.subset(new), mount, pan[new], tilt[new], px[new], X[new], "linear", 1.0)
        if np.array_equal(new, inl):
            break
        inl = new
    fit = _result(cams, mount, pan, tilt, px, X, inl, threshold_px, sigma_px)
    if not head_error_sensitivity:
        return fit
    J = head_error_jacobian(cams.subset(inl), fit.mount, pan[inl], tilt[inl], px[inl], X[inl])
    return replace(fit, mount=replace(fit.mount, head_error_jacobian=J))


#: step (radians) of a head error for :func:`head_error_jacobian`
_HEAD_ERROR_STEP = 1e-6


def head_error_jacobian(cams, mount: Mount, pan, tilt, px, X) -> np.ndarray:
    """d (mount parameters) / d (tilt-axis error, base roll) (6, 2) of the least-squares registration on these
    (inlier) observations: the fit redone from ``mount`` on heads whose error is moved by +-1e-6 rad, the
    parameters as in the covariance (dx, dy, dz m; a small rotation of the base, rad), central differences."""
    cols = []
    for i in range(2):  # the tilt-axis error, the base roll
        ends = []
        for sign in (1.0, -1.0):
            errors = list(mount.head_errors)
            errors[i] += sign * _HEAD_ERROR_STEP
            m = _solve(cams, mount.with_head_errors(errors), pan, tilt, px, X, "linear", 1.0)
            ends.append(np.r_[m.position - mount.position,
                              rotvec_from_rotation(mount.world_from_base.T @ m.world_from_base)])
        cols.append((ends[0] - ends[1]) / (2 * _HEAD_ERROR_STEP))
    return np.column_stack(cols)


def _inliers(cams, mount, pan, tilt, px, X, threshold_px) -> np.ndarray:
    r = px - _predict(cams, mount, pan, tilt, X)
    with np.errstate(invalid="ignore"):
        return np.hypot(r[:, 0], r[:, 1]) <= threshold_px


def _result(cams, mount, pan, tilt, px, X, inl, threshold_px, sigma_px) -> MountFit:
    r_all = px - _predict(cams, mount, pan, tilt, X)
    r = r_all[inl]
    n = int(inl.sum())
    ssr = float(np.sum(r * r))
    rms = float(np.sqrt(ssr / n))
    J = _jacobian(cams.subset(inl), mount, pan[inl], tilt[inl], px[inl], X[inl])
    JtJ = J.T @ J
    s = np.linalg.svd(J, compute_uv=False)
    if not s[-1] > 1e-9 * s[0]:
        raise DegenerateDataError("the observations do not fix the mount (a rank-deficient Jacobian): use world "
                                  "points that are not on one line through the camera, at several pixels")
    estimated = sigma_px is None
    if estimated:
        dof = 2 * n - 6
        sigma = float(np.sqrt(ssr / dof)) if dof > 0 else float("nan")
    else:
        sigma = as_positive(sigma_px, "pixel noise sigma", "pixels")
    cov = sigma ** 2 * np.linalg.inv(JtJ) if np.isfinite(sigma) else None
    fitted = Mount(position=mount.position, world_from_base=mount.world_from_base, covariance=cov, rms_px=rms,
                   extra={"observations": len(px), "inliers": n}, head_errors=mount.head_errors)
    return MountFit(mount=fitted, residuals_px=r_all, inliers=inl, rms_px=rms, sigma_px=sigma,
                    sigma_estimated=estimated, threshold_px=float(threshold_px))


def mount_from_camera_matrix(rotation, camera_center, pan: float, tilt: float, head_errors=(0.0, 0.0)) -> Mount:
    """The mount from one camera's world-to-camera ``rotation`` (3, 3) and ``camera_center`` (3,) taken at head
    pose (pan, tilt) radians: ``world_from_base = rotation^T B(pan, tilt; δ, ρ)^T`` (``head_errors`` (δ, ρ)
    radians). No covariance (one matrix has none of the head's)."""
    R = as_finite(rotation, "rotation")
    if R.shape != (3, 3):
        raise InputError(f"rotation must be 3x3, got {R.shape}")
    W = nearest_rotation(R.T @ base_from_camera_of(pan, tilt, head_errors).T)
    return Mount(position=as_finite(camera_center, "camera centre"), world_from_base=W, head_errors=head_errors)


def rotation_error(a: Mount, b: Mount) -> float:
    """Angle (radians) of the rotation between two mounts' bases."""
    return float(np.linalg.norm(rotvec_from_rotation(a.world_from_base.T @ b.world_from_base)))
