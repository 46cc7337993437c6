"""Target-free calibration of a PTZ camera from a sweep: the joint fit of ``ptzcal selfcal`` (design 9.2).

Every frame k has device readings ``(p_k, t_k, z_k)``. Its head pose comes from the unit mappings and the
head's errors: ``ψ_k = σ_p s_p p_k`` (the pan offset is a gauge: a common pan turns every frame alike and
cancels in every relative rotation, so it is fixed at 0), ``τ_k = τ_0 + σ_t s_t t_k`` (σ the direction ±1, s
the scale), ``B_k = Ry(ψ_k) Rz(δ) Rx(τ_k) Rz(ρ)`` (:mod:`ptzcal.geometry.head`: δ the tilt axis leaning
towards the pan axis, ρ the base roll). Its intrinsics come from its zoom step: square pixels, one focal
length per zoom step (``log f`` free per step), the principal point as a polynomial in the normalized zoom
(degree ``min(1, steps - 1)``), radial distortion ``k1`` (OpenCV's ``r_d = r (1 + k1 r^2)`` on normalized
coordinates) as a polynomial of degree ``min(2, steps - 1)``.

Residuals: for every inlier match of every overlapping pair, the symmetric transfer error in pixels: a pixel
of frame i undistorted, turned by ``R_ij = B_j^T B_i``, distorted and projected into frame j, and the
reverse. Vectorized over all matches (no loop over points), with its analytic Jacobian
(:func:`residuals_and_jacobian`); Levenberg-Marquardt on the normal equations (:func:`_solve`) with a soft-L1
loss, then a trimmed linear polish. Standard errors: the sandwich ``(J^T J)^-1 J^T Sigma J (J^T J)^-1`` with
each match's 4x4 residual covariance from the derivatives with respect to its own pixels (noise of equal sigma
on both images), sigma^2 from the residuals.

Example
-------
>>> import numpy as np
>>> from ptzcal.synth.sweep import make_sweep, default_model
>>> s = make_sweep(0, n_points=150, noise_px=0.3, model=default_model((640, 480), (500.0, 500.0), zoom_steps=1),
...                commanded=[[-600, 500, 0], [0, 500, 0], [600, 500, 0], [600, 100, 0], [0, 100, 0]])
>>> obs = Observations.from_pairs([(p.first, p.second, p.pts1, p.pts2) for p in s.pairs], s.device_pan,
...                               s.device_tilt, s.zoom, (640, 480))
>>> fit = fit_selfcal(obs, initial_guess(obs), distortion=False)
>>> bool(abs(fit.focal_px[0] / 500 - 1) < 0.01), bool(abs(np.degrees(fit.pan_scale) / 0.01 - 1) < 0.01)
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import DegenerateDataError, EstimationError, InputError
from .head import head_rotation, head_rotation_derivatives
from .rotations import Rx, pan_tilt_from_direction
from .validate import as_finite, as_image_size

#: soft-L1 scale (px) of the robust fit
LOSS_SCALE_PX = 1.5
#: Newton iterations of the radial undistortion (quadratic convergence: 1e-15 after 5 for |k1 r^2| < 0.3)
UNDISTORT_ITERATIONS = 6


# ------------------------------------------------------------------------------------ the data
@dataclass
class Observations:
    """Matched pixels of overlapping frames of a sweep and each frame's readings.

    ``X1``, ``X2`` (M, 2): inlier matches, frame ``fi`` and frame ``fj`` (M,) of each; ``pan``, ``tilt`` (N,):
    device readings; ``zoom`` (N,) zoom readings, ``steps`` (S,) their distinct values and ``step`` (N,) the
    step of each frame; ``image_size`` (w, h).
    """

    X1: np.ndarray
    X2: np.ndarray
    fi: np.ndarray
    fj: np.ndarray
    pan: np.ndarray
    tilt: np.ndarray
    zoom: np.ndarray
    steps: np.ndarray
    step: np.ndarray
    image_size: tuple[int, int]
    pair_index: np.ndarray = field(default=None, repr=False)

    @classmethod
    def from_pairs(cls, pairs, pan, tilt, zoom, image_size) -> Observations:
        """From ``(i, j, pts_i, pts_j)`` inlier matches (frame indices into the readings)."""
        pan, tilt, zoom = (as_finite(a, name).ravel() for a, name in ((pan, "pan readings"), (tilt, "tilt readings"),
                                                                       (zoom, "zoom readings")))
        n = pan.size
        if not (tilt.size == zoom.size == n) or n < 3:
            raise InputError(f"readings must give pan, tilt and zoom for each of at least 3 frames, got {pan.size}, "
                             f"{tilt.size}, {zoom.size}")
        if not pairs:
            raise DegenerateDataError("no overlapping pairs of frames: nothing to calibrate from")
        X1 = np.concatenate([np.asarray(p[2], dtype=np.float64) for p in pairs])
        X2 = np.concatenate([np.asarray(p[3], dtype=np.float64) for p in pairs])
        counts = [len(p[2]) for p in pairs]
        fi = np.repeat([p[0] for p in pairs], counts).astype(int)
        fj = np.repeat([p[1] for p in pairs], counts).astype(int)
        steps, step = np.unique(zoom, return_inverse=True)
        return cls(X1, X2, fi, fj, pan, tilt, zoom, steps, step, as_image_size(image_size),
                   np.repeat(np.arange(len(pairs)), counts))

    def subset(self, keep) -> Observations:
        """The matches where ``keep`` (M,) is True (same frames and readings)."""
        return Observations(self.X1[keep], self.X2[keep], self.fi[keep], self.fj[keep], self.pan, self.tilt,
                            self.zoom, self.steps, self.step, self.image_size, self.pair_index[keep])

    @property
    def zoom_normalized(self) -> np.ndarray:
        """Zoom readings mapped to [0, 1] over the sweep's steps (0 for a single step), per frame."""
        lo, hi = self.steps[0], self.steps[-1]
        return (self.zoom - lo) / (hi - lo) if hi > lo else np.zeros_like(self.zoom)

    @property
    def center(self) -> np.ndarray:
        w, h = self.image_size
        return np.array([(w - 1) / 2.0, (h - 1) / 2.0])


# ------------------------------------------------------------------------------------ the parameters
@dataclass
class Layout:
    """Where each parameter lives in the vector x, for S zoom steps and the polynomial degrees."""

    n_steps: int
    pp_degree: int
    k1_degree: int
    distortion: bool

    @property
    def names(self) -> list[str]:
        out = [f"log_focal[{s}]" for s in range(self.n_steps)]
        out += [f"ox[{d}]" for d in range(self.pp_degree + 1)] + [f"oy[{d}]" for d in range(self.pp_degree + 1)]
        if self.distortion:
            out += [f"k1[{d}]" for d in range(self.k1_degree + 1)]
        return out + ["pan_scale", "tilt_scale", "tilt_offset", "tilt_axis_error", "base_roll"]

    def index(self, name: str) -> int:
        return self.names.index(name)

    def split(self, x):
        """(log f (S,), ox coeffs, oy coeffs, k1 coeffs, pan_scale, tilt_scale, tilt_offset, delta, rho)."""
        S, d, e = self.n_steps, self.pp_degree + 1, self.k1_degree + 1
        k = S
        ox, oy = x[k:k + d], x[k + d:k + 2 * d]
        k += 2 * d
        if self.distortion:
            k1, k = x[k:k + e], k + e
        else:
            k1 = np.zeros(1)
        return (x[:S], ox, oy, k1, *x[k:k + 5])


def _poly(coeffs, z):
    return sum(c * z ** m for m, c in enumerate(coeffs))


def frame_intrinsics(layout: Layout, x, obs: Observations):
    """Per frame: focal (N,), principal point (N, 2) and k1 (N,) from the parameters."""
    logf, ox, oy, k1c, *_ = layout.split(x)
    zn = obs.zoom_normalized
    f = np.exp(logf)[obs.step]
    c = obs.center + np.column_stack([_poly(ox, zn), _poly(oy, zn)])
    k1 = _poly(k1c, zn) if layout.distortion else np.zeros(len(zn))
    return f, c, k1


def frame_bases(layout: Layout, x, obs: Observations, directions) -> np.ndarray:
    """Camera-to-base rotation (N, 3, 3) of every frame from its readings."""
    *_, sp, st, t0, delta, rho = layout.split(x)
    psi = directions[0] * sp * obs.pan
    tau = t0 + directions[1] * st * obs.tilt
    return head_rotation(psi, tau, delta, rho)


def undistort_normalized(xy, k1) -> np.ndarray:
    """Undistorted normalized coordinates (M, 2) of distorted ones, radial ``r_d = r (1 + k1 r^2)`` (Newton)."""
    rd = np.hypot(xy[:, 0], xy[:, 1])
    r = rd.copy()
    for _ in range(UNDISTORT_ITERATIONS):  # a fixed handful of vectorized Newton steps
        r = r - (r + k1 * r ** 3 - rd) / (1 + 3 * k1 * r ** 2)
    scale = np.where(rd > 0, r / np.where(rd > 0, rd, 1.0), 1.0)
    return xy * scale[:, None]


def _transfer(xa, fa, ca, ka, fb, cb, kb, R) -> np.ndarray:
    """Pixels of frame a (M, 2) to frame b: undistort, turn by R (M, 3, 3), distort, project."""
    n = undistort_normalized((xa - ca) / fa[:, None], ka)
    d = np.einsum("mij,mj->mi", R, np.column_stack([n, np.ones(len(n))]))
    z = np.where(np.abs(d[:, 2]) < 1e-12, 1e-12, d[:, 2])
    m = d[:, :2] / z[:, None]
    m = m * (1 + kb * np.sum(m * m, axis=1))[:, None]
    return m * fb[:, None] + cb


def _pair_rotations(layout: Layout, x, obs: Observations, directions, jacobian: bool = False):
    """``R_ij = B_j^T B_i`` per match (M, 3, 3), computed once per pair of frames; with ``jacobian`` also its
    derivatives (M, 5, 3, 3) with respect to (pan_scale, tilt_scale, tilt_offset, tilt_axis_error, base_roll)."""
    *_, sp, st, t0, delta, rho = layout.split(x)
    n = obs.pan.size
    pairs, inverse = np.unique(obs.fi * n + obs.fj, return_inverse=True)
    i, j = pairs // n, pairs % n
    psi = directions[0] * sp * obs.pan
    tau = t0 + directions[1] * st * obs.tilt
    if not jacobian:
        B = head_rotation(psi, tau, delta, rho)
        return (np.swapaxes(B[j], 1, 2) @ B[i])[inverse], None
    B, dB_angles = head_rotation_derivatives(psi, tau, delta, rho)  # d/d(psi, tau, delta, rho)
    dB = np.stack([dB_angles[:, 0] * (directions[0] * obs.pan)[:, None, None],
                   dB_angles[:, 1] * (directions[1] * obs.tilt)[:, None, None],
                   dB_angles[:, 1], dB_angles[:, 2], dB_angles[:, 3]], axis=1)
    Bj_T = np.swapaxes(B[j], 1, 2)
    R = Bj_T @ B[i]
    dR = np.swapaxes(dB[j], 2, 3) @ B[i][:, None] + Bj_T[:, None] @ dB[i]
    return R[inverse], dR[inverse]


def _transfer_jacobian(xa, fa, ca, ka, fb, cb, kb, R, dR) -> dict:
    """The transfer of :func:`_transfer` and its derivatives, per match: ``out`` (M, 2) and, each (M, 2, ...):
    ``log_fa``, ``ka``, ``log_fb``, ``kb`` (M, 2); ``ca``, ``xa`` (M, 2, 2) (d out / d cb is the identity);
    ``head`` (M, 2, 5) through ``dR`` (M, 5, 3, 3).

    Chain: ``n_d = (x_a - c_a) / f_a``; ``u`` solves ``u (1 + k_a |u|^2) = n_d`` (so ``du/dn_d = D^-1`` with
    ``D = (1 + k_a |u|^2) I + 2 k_a u u^T`` and ``du/dk_a = -D^-1 u |u|^2``); ``p = R [u, 1]``;
    ``m = p_xy / p_z``; ``out = f_b m (1 + k_b |m|^2) + c_b``."""
    nd = (xa - ca) / fa[:, None]
    u = undistort_normalized(nd, ka)
    uu = np.sum(u * u, axis=1)
    eye = np.eye(2)
    D = (1 + ka * uu)[:, None, None] * eye + 2 * ka[:, None, None] * u[:, :, None] * u[:, None, :]
    det = D[:, 0, 0] * D[:, 1, 1] - D[:, 0, 1] * D[:, 1, 0]
    Dinv = np.stack([np.stack([D[:, 1, 1], -D[:, 0, 1]], -1), np.stack([-D[:, 1, 0], D[:, 0, 0]], -1)], -2)
    Dinv /= det[:, None, None]
    v = np.column_stack([u, np.ones(len(u))])
    p = np.einsum("mij,mj->mi", R, v)
    z = np.where(np.abs(p[:, 2]) < 1e-12, 1e-12, p[:, 2])
    m = p[:, :2] / z[:, None]
    mm = np.sum(m * m, axis=1)
    md = m * (1 + kb * mm)[:, None]
    dm_dp = np.zeros((len(m), 2, 3))
    dm_dp[:, 0, 0] = dm_dp[:, 1, 1] = 1 / z
    dm_dp[:, :, 2] = -m / z[:, None]
    E = (1 + kb * mm)[:, None, None] * eye + 2 * kb[:, None, None] * m[:, :, None] * m[:, None, :]
    dout_dp = fb[:, None, None] * (E @ dm_dp)
    dout_du = dout_dp @ R[:, :, :2]
    dout_dnd = dout_du @ Dinv
    return {"out": md * fb[:, None] + cb,
            "log_fa": -np.einsum("mij,mj->mi", dout_dnd, nd),
            "ca": -dout_dnd / fa[:, None, None],
            "xa": dout_dnd / fa[:, None, None],
            "ka": -np.einsum("mij,mj->mi", dout_dnd, u) * uu[:, None],
            "head": np.einsum("mij,mkj->mik", dout_dp, np.einsum("mkjl,ml->mkj", dR, v)),
            "log_fb": md * fb[:, None],
            "kb": m * (mm * fb)[:, None]}


def residuals_per_match(layout: Layout, x, obs: Observations, directions, X1=None, X2=None) -> np.ndarray:
    """(M, 4): forward (frame j) and backward (frame i) transfer errors of every match, pixels."""
    X1 = obs.X1 if X1 is None else X1
    X2 = obs.X2 if X2 is None else X2
    f, c, k1 = frame_intrinsics(layout, x, obs)
    Rij, _ = _pair_rotations(layout, x, obs, directions)
    i, j = obs.fi, obs.fj
    fwd = _transfer(X1, f[i], c[i], k1[i], f[j], c[j], k1[j], Rij) - X2
    bwd = _transfer(X2, f[j], c[j], k1[j], f[i], c[i], k1[i], np.swapaxes(Rij, 1, 2)) - X1
    return np.concatenate([fwd, bwd], axis=1)


def _jacobian_side(t: dict, step_a, step_b, zn_a, zn_b, n_steps: int, powers: dict, distortion: bool):
    """The Jacobian (M, 2, P) of one transfer direction (a to b) from :func:`_transfer_jacobian`'s derivatives,
    columns in :class:`Layout` order: log f per step (one-hot by the frames' steps), the principal-point and k1
    polynomial coefficients (powers of the normalized zoom), the five head parameters."""
    one_a, one_b = np.eye(n_steps)[step_a], np.eye(n_steps)[step_b]
    blocks = [t["log_fa"][:, :, None] * one_a[:, None, :] + t["log_fb"][:, :, None] * one_b[:, None, :]]
    Va, Vb = zn_a[:, None] ** powers["pp"], zn_b[:, None] ** powers["pp"]
    for axis in (0, 1):  # ox then oy coefficients; d out / d c_b is the identity
        blocks.append(t["ca"][:, :, axis, None] * Va[:, None, :] + np.eye(2)[axis][None, :, None] * Vb[:, None, :])
    if distortion:
        Wa, Wb = zn_a[:, None] ** powers["k1"], zn_b[:, None] ** powers["k1"]
        blocks.append(t["ka"][:, :, None] * Wa[:, None, :] + t["kb"][:, :, None] * Wb[:, None, :])
    blocks.append(t["head"])
    return np.concatenate(blocks, axis=2)


def residuals_and_jacobian(layout: Layout, x, obs: Observations, directions):
    """The residuals (M, 4) of :func:`residuals_per_match`, their Jacobian (M, 4, P) with respect to the
    parameters x (P,) and (M, 4, 4) with respect to each match's own pixels ``(x1, y1, x2, y2)``, analytic
    (:func:`_transfer_jacobian`) and vectorized over the matches."""
    f, c, k1 = frame_intrinsics(layout, x, obs)
    R, dR = _pair_rotations(layout, x, obs, directions, jacobian=True)
    i, j = obs.fi, obs.fj
    fwd = _transfer_jacobian(obs.X1, f[i], c[i], k1[i], f[j], c[j], k1[j], R, dR)
    bwd = _transfer_jacobian(obs.X2, f[j], c[j], k1[j], f[i], c[i], k1[i], np.swapaxes(R, 1, 2),
                             np.swapaxes(dR, 2, 3))
    zn, S = obs.zoom_normalized, layout.n_steps
    powers = {"pp": np.arange(layout.pp_degree + 1), "k1": np.arange(layout.k1_degree + 1)}
    J = np.concatenate([_jacobian_side(t, obs.step[a], obs.step[b], zn[a], zn[b], S, powers, layout.distortion)
                        for t, a, b in ((fwd, i, j), (bwd, j, i))], axis=1)
    M = len(i)
    G = np.zeros((M, 4, 4))
    G[:, 0:2, 0:2], G[:, 2:4, 2:4] = fwd["xa"], bwd["xa"]
    G[:, 0:2, 2:4] = G[:, 2:4, 0:2] = -np.eye(2)
    r = np.concatenate([fwd["out"] - obs.X2, bwd["out"] - obs.X1], axis=1)
    return r, J, G


# ------------------------------------------------------------------------------------ the start
@dataclass
class Start:
    """A closed-form start: focal per step (px), unit slopes (rad per device unit, signed), tilt offset (rad)."""

    focal_px: np.ndarray
    pan_slope: float
    tilt_slope: float
    tilt_offset: float


def initial_guess(obs: Observations, frame_focals=None, rotations=None) -> Start:
    """Focal per step: the median of ``frame_focals`` (N,) over its frames (default: the closed form of every
    pair's homography, :func:`ptzcal.geometry.zoom_pair.focals_from_homography`); units: the regression of the
    absolute pan and tilt of the chained rotations ``rotations`` (N, 3, 3, frame 0 to frame k) on the device
    readings, for the first frame's tilt that fits best (a grid from -80 to 80 degrees)."""
    if frame_focals is None or rotations is None:
        frame_focals, rotations = _pair_start(obs)
    frame_focals = np.asarray(frame_focals, dtype=np.float64)
    focal = np.array([np.nanmedian(frame_focals[obs.step == s]) for s in range(len(obs.steps))])
    if not np.all(np.isfinite(focal)):
        bad = [f"{obs.steps[s]:g}" for s in np.flatnonzero(~np.isfinite(focal))]
        raise DegenerateDataError(f"no focal length could be started at zoom {', '.join(bad)}: its frames turn too "
                                  "little between overlapping pairs")
    ok = np.isfinite(rotations[:, 0, 0])  # frames connected to the first one (the others have no pairs)
    if ok.sum() < 3:
        raise DegenerateDataError("fewer than 3 frames are connected by overlapping pairs")
    rotations = rotations[ok]
    best = None
    for tilt0 in np.radians(np.arange(-80.0, 81.0, 5.0)):
        B = Rx(tilt0) @ np.swapaxes(rotations, 1, 2)       # B_k = B_0 R_0k^T with B_0 = Rx(tilt0)
        pan, tilt = pan_tilt_from_direction(B[:, :, 2])
        pan = np.unwrap(pan)
        A_p = np.column_stack([np.ones(ok.sum()), obs.pan[ok]])
        A_t = np.column_stack([np.ones(ok.sum()), obs.tilt[ok]])
        cp, rp = np.linalg.lstsq(A_p, pan, rcond=None)[:2]
        ct, rt = np.linalg.lstsq(A_t, tilt, rcond=None)[:2]
        cost = float(np.sum((A_p @ cp - pan) ** 2) + np.sum((A_t @ ct - tilt) ** 2))
        if best is None or cost < best[0]:
            best = (cost, cp, ct)
    _, cp, ct = best
    if cp[1] == 0 or ct[1] == 0:
        raise DegenerateDataError("the pan or the tilt readings do not change: the unit mappings are not determined")
    return Start(focal, float(cp[1]), float(ct[1]), float(ct[0]))


def _pair_start(obs: Observations):
    """Per-frame focal lengths (median of each pair's closed form, NaN when none) and the rotations chained from
    frame 0 (``K_j^-1 H K_i`` with the per-step median focal lengths), from a least-squares homography per pair."""
    import cv2

    from .rotations import nearest_rotation
    from .zoom_pair import focals_by_search, focals_from_homography

    c = obs.center
    n = obs.pan.size
    votes: list[list[float]] = [[] for _ in range(n)]
    prepared = []
    for k in np.unique(obs.pair_index):  # one homography per pair (tens of pairs), vectorized inside
        sel = obs.pair_index == k
        i, j = int(obs.fi[sel][0]), int(obs.fj[sel][0])
        if sel.sum() < 8:
            continue
        Hc, _ = cv2.findHomography(obs.X1[sel] - c, obs.X2[sel] - c, 0)
        if Hc is None:
            continue
        T = np.array([[1.0, 0, c[0]], [0, 1, c[1]], [0, 0, 1]])
        H = T @ Hc @ np.linalg.inv(T)
        try:
            fi, fj = focals_from_homography(H, c, c)
        except EstimationError:
            fi, fj = focals_by_search(H, c, c, float(max(obs.image_size)))
        votes[i].append(fi)
        votes[j].append(fj)
        prepared.append({"i": i, "j": j, "H": H})
    frame_f = np.array([np.median(v) if v else np.nan for v in votes])
    step_f = np.array([np.nanmedian(frame_f[obs.step == s]) if np.any(np.isfinite(frame_f[obs.step == s]))
                       else np.nan for s in range(len(obs.steps))])
    if not np.all(np.isfinite(step_f)):
        return frame_f, np.tile(np.eye(3), (n, 1, 1))  # initial_guess names the zoom step without a start
    K = np.zeros((n, 3, 3))
    K[:, 0, 0] = K[:, 1, 1] = step_f[obs.step]
    K[:, :2, 2] = c
    K[:, 2, 2] = 1
    R = np.full((n, 3, 3), np.nan)
    root = min(p["i"] for p in prepared)
    R[root] = np.eye(3)
    edges = [(p["i"], p["j"], nearest_rotation(np.linalg.inv(K[p["j"]]) @ p["H"] @ K[p["i"]])) for p in prepared]
    changed = True
    while changed:  # breadth-first over the (small) frame graph; frames without pairs stay NaN
        changed = False
        for i, j, Rij in edges:
            if np.isfinite(R[i, 0, 0]) and not np.isfinite(R[j, 0, 0]):
                R[j], changed = Rij @ R[i], True
            elif np.isfinite(R[j, 0, 0]) and not np.isfinite(R[i, 0, 0]):
                R[i], changed = Rij.T @ R[j], True
    return frame_f, R


# ------------------------------------------------------------------------------------ the fit
@dataclass
class SelfcalFit:
    """The result of :func:`fit_selfcal` (radians and pixels inside; see ``as_dict`` for the units written)."""

    layout: Layout
    x: np.ndarray
    directions: tuple[int, int]
    covariance: np.ndarray
    obs: Observations
    rms_px: float
    inliers: int
    matches: int
    sigma_px: float
    residuals: np.ndarray = field(repr=False, default=None)
    nfev: tuple = ()

    def _se(self, name: str) -> float:
        k = self.layout.index(name)
        return float(np.sqrt(self.covariance[k, k]))

    @property
    def focal_px(self) -> np.ndarray:
        return np.exp(self.layout.split(self.x)[0])

    @property
    def focal_se_px(self) -> np.ndarray:
        S = self.layout.n_steps
        return self.focal_px * np.sqrt(np.diag(self.covariance)[:S])

    def step_values(self):
        """Per zoom step: principal point (S, 2), k1 (S,), and their standard errors (S, 2), (S,)."""
        zs = self.obs.steps
        zn = (zs - zs[0]) / (zs[-1] - zs[0]) if zs[-1] > zs[0] else np.zeros_like(zs)
        _, ox, oy, k1c, *_ = self.layout.split(self.x)
        d = self.layout.pp_degree + 1
        V = np.column_stack([zn ** m for m in range(d)])
        S = self.layout.n_steps
        cov = self.covariance
        pp = self.obs.center + np.column_stack([V @ ox, V @ oy])
        se_x = np.sqrt(np.einsum("sa,ab,sb->s", V, cov[S:S + d, S:S + d], V))
        se_y = np.sqrt(np.einsum("sa,ab,sb->s", V, cov[S + d:S + 2 * d, S + d:S + 2 * d], V))
        if self.layout.distortion:
            e = self.layout.k1_degree + 1
            W = np.column_stack([zn ** m for m in range(e)])
            k = S + 2 * d
            k1 = W @ k1c
            k1_se = np.sqrt(np.einsum("sa,ab,sb->s", W, cov[k:k + e, k:k + e], W))
        else:
            k1, k1_se = np.zeros(S), np.zeros(S)
        return pp, k1, np.column_stack([se_x, se_y]), k1_se

    @property
    def pan_scale(self) -> float:
        return float(self.layout.split(self.x)[4])

    @property
    def tilt_scale(self) -> float:
        return float(self.layout.split(self.x)[5])

    @property
    def tilt_offset(self) -> float:
        return float(self.layout.split(self.x)[6])

    @property
    def tilt_axis_error(self) -> float:
        return float(self.layout.split(self.x)[7])

    @property
    def base_roll(self) -> float:
        return float(self.layout.split(self.x)[8])

    def se(self, name: str) -> float:
        """Standard error of a named scalar parameter (``pan_scale``, ``tilt_offset``, ...), radians."""
        return self._se(name)


def layout_for(obs: Observations, distortion: bool = True) -> Layout:
    S = len(obs.steps)
    return Layout(S, min(1, S - 1), min(2, S - 1), bool(distortion))


def fit_selfcal(obs: Observations, start: Start, distortion: bool = True, progress=None) -> SelfcalFit:
    """The joint robust fit (module docstring) from a :class:`Start`. Returns a :class:`SelfcalFit`.
    ``progress(stage, done, total)`` is called after each stage when given.

    EstimationError when the fit does not converge to finite values, DegenerateDataError when the data do not
    determine every parameter (``sigma^2 (J^T J)`` singular)."""
    _check_spread(obs)
    layout = layout_for(obs, distortion)
    directions = (1 if start.pan_slope > 0 else -1, 1 if start.tilt_slope > 0 else -1)
    x0 = np.zeros(len(layout.names))
    x0[:layout.n_steps] = np.log(start.focal_px)
    k = layout.index("pan_scale")
    x0[k:k + 3] = abs(start.pan_slope), abs(start.tilt_slope), start.tilt_offset

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        if not np.all(np.isfinite(residuals_per_match(layout, x0, obs, directions))):
            raise EstimationError("the start gives no finite prediction: the matches do not describe a turning camera")
        robust = _solve(layout, obs, directions, x0, loss="soft_l1", max_nfev=200)
        if progress:
            progress("fitting", 1, 2)
        r = robust.fun.reshape(-1, 4)
        norm = np.sqrt(np.sum(r * r, axis=1) / 2)
        scale = max(1.4826 * np.median(norm), 0.05)
        keep = norm <= max(3.0 * scale, 2.0 * LOSS_SCALE_PX)
        kept = obs.subset(keep)
        polish = _solve(layout, kept, directions, robust.x, loss="linear", max_nfev=100)
    if progress:
        progress("fitting", 2, 2)
    x = polish.x
    if not np.all(np.isfinite(x)):
        raise EstimationError("the self-calibration diverged (non-finite parameters)")
    res, J, G = residuals_and_jacobian(layout, x, kept, directions)
    cov, sigma = _covariance(layout, x, res, J, G)
    rms = float(np.sqrt(np.sum(res ** 2) / (2 * len(res))))
    return SelfcalFit(layout, x, directions, cov, kept, rms, int(keep.sum()), len(keep), sigma, res,
                      (robust.nfev, polish.nfev))


@dataclass
class _Solution:
    x: np.ndarray
    fun: np.ndarray
    nfev: int
    converged: bool


def _solve(layout, obs, directions, x0, loss: str, max_nfev: int) -> _Solution:
    """Minimize ``sum rho(r^2)`` (``loss`` ``linear`` or scipy's ``soft_l1`` at ``LOSS_SCALE_PX``) over the
    residuals of ``obs`` by Levenberg-Marquardt on the normal equations with the analytic Jacobian.

    With a dozen parameters and 10^5 residuals, ``J^T W J`` (P x P) costs a few milliseconds where the SVD or QR
    of ``J`` that ``scipy.optimize.least_squares`` does at each step costs a tenth of a second; the robust loss
    enters as iteratively reweighted least squares (``W = rho'(r^2)``), whose fixed point is the minimum of the
    robust cost. Steps are accepted when the cost drops (damping ``lambda diag(J^T W J)``, Marquardt); the fit
    stops when the cost changes by less than 1e-10 of itself or the scaled step is below 1e-10."""
    P = len(layout.names)

    def fun(x):
        return residuals_per_match(layout, x, obs, directions).ravel()

    def fun_jac(x):
        r, J, _ = residuals_and_jacobian(layout, x, obs, directions)
        return r.ravel(), J.reshape(-1, P)

    x = np.asarray(x0, dtype=np.float64).copy()
    r, J = fun_jac(x)
    cost, nfev, lam = _robust_cost(r, loss), 1, 1e-3
    while nfev < max_nfev:
        w = _robust_weights(r, loss)
        H = (J * w[:, None]).T @ J
        g = J.T @ (w * r)
        diag = np.where(np.diag(H) > 0, np.diag(H), 1.0)
        step = _damped_step(H, g, diag, x, fun, cost, lam, loss, max_nfev - nfev)
        nfev += step["nfev"]
        if step["x"] is None:  # no step lowers the cost: a minimum to working precision
            return _Solution(x, r, nfev, True)
        small = np.sqrt(np.sum(diag * step["dx"] ** 2)) < 1e-10 * (1e-10 + np.sqrt(np.sum(diag * x ** 2)))
        flat = cost - step["cost"] < 1e-10 * cost
        x, cost, lam = step["x"], step["cost"], max(step["lam"] / 3, 1e-12)
        r, J = fun_jac(x)
        if small or flat:
            return _Solution(x, r, nfev, True)
    return _Solution(x, r, nfev, False)


def _damped_step(H, g, diag, x, fun, cost, lam, loss, budget) -> dict:
    """The Levenberg-Marquardt step from x: ``(H + lam diag) dx = -g``, raising lam (x 4) until the cost drops.
    Returns the new ``x`` (None when none within ``budget`` evaluations or lam 1e10 does), ``dx``, ``cost``,
    ``lam`` and ``nfev``."""
    nfev = 0
    while nfev < budget and lam < 1e10:
        try:
            dx = np.linalg.solve(H + lam * np.diag(diag), -g)
        except np.linalg.LinAlgError:
            lam *= 4
            continue
        r = fun(x + dx)
        nfev += 1
        c = _robust_cost(r, loss) if np.all(np.isfinite(r)) else np.inf
        if c < cost:
            return {"x": x + dx, "dx": dx, "cost": c, "lam": lam, "nfev": nfev}
        lam *= 4
    return {"x": None, "nfev": nfev}


def _robust_cost(r, loss: str) -> float:
    """``sum rho(r^2)``: ``r^2`` (linear) or ``2 s^2 (sqrt(1 + r^2 / s^2) - 1)`` (soft-L1 at s = LOSS_SCALE_PX)."""
    if loss == "linear":
        return float(r @ r)
    z = (r / LOSS_SCALE_PX) ** 2
    return float(2 * LOSS_SCALE_PX ** 2 * np.sum(np.sqrt(1 + z) - 1))


def _robust_weights(r, loss: str) -> np.ndarray:
    """``rho'(r^2)`` per residual: 1 (linear) or ``1 / sqrt(1 + r^2 / s^2)`` (soft-L1)."""
    if loss == "linear":
        return np.ones_like(r)
    return 1 / np.sqrt(1 + (r / LOSS_SCALE_PX) ** 2)


def _check_spread(obs: Observations) -> None:
    if np.ptp(obs.pan) == 0 or np.ptp(obs.tilt) == 0:
        axis = "pan" if np.ptp(obs.pan) == 0 else "tilt"
        raise DegenerateDataError(f"every frame has the same {axis} reading: the {axis} units, the tilt offset and the "
                                  "head's errors need a sweep that pans at two tilts or more")


def _covariance(layout, x, res, J, G) -> tuple[np.ndarray, float]:
    """Sandwich covariance of the parameters (see the module docstring) and the pixel noise sigma (px) from the
    residuals (M, 4), their Jacobian (M, 4, P) and their derivatives (M, 4, 4) with respect to the pixels."""
    S = G @ np.swapaxes(G, 1, 2)
    r = res.ravel()
    n = len(G)
    J = J.reshape(4 * n, -1)
    dof = max(1.0 - x.size / (4.0 * n), 1e-3)
    sigma2 = float(r @ r) / max(float(np.trace(S, axis1=1, axis2=2).sum()) * dof, 1e-300)
    scale = np.linalg.norm(J, axis=0)
    if not np.all(np.isfinite(J)) or np.any(scale == 0):
        bad = [layout.names[k] for k in np.flatnonzero(~(scale > 0))]
        raise DegenerateDataError(f"the sweep does not determine {', '.join(bad) or 'the parameters'}")
    Js = J / scale
    sv = np.linalg.svd(Js, compute_uv=False)
    if sv[-1] < 1e-9 * sv[0]:
        raise DegenerateDataError("the sweep does not determine every parameter (a near-singular fit): pan and tilt "
                                  "over a wider range, at several zoom steps, with overlapping frames")
    bread = np.linalg.inv(Js.T @ Js)
    Jb = Js.reshape(n, 4, -1)
    meat = np.einsum("nap,nab,nbq->pq", Jb, S, Jb)
    return sigma2 * (bread @ meat @ bread) / np.outer(scale, scale), float(np.sqrt(sigma2))
