"""Target-free calibration of a PTZ camera from a sweep: the joint fit of ``ptzcal selfcal`` (design 9.2).

Every frame k has device readings ``(p_k, t_k, z_k)``. Its head pose comes from the unit mappings and the
head's errors: ``ψ_k = σ_p s_p p_k`` (the pan offset is a gauge: a common pan turns every frame alike and
cancels in every relative rotation, so it is fixed at 0), ``τ_k = τ_0 + σ_t s_t t_k`` (σ the direction ±1, s
the scale), ``B_k = Ry(ψ_k) Rz(δ) Rx(τ_k) Rz(ρ)`` (:mod:`ptzcal.geometry.head`: δ the tilt axis leaning
towards the pan axis, ρ the base roll). Its intrinsics come from its zoom step: one focal length per zoom step
(``log f`` free per step), square pixels (or, with ``aspect``, one ratio ``fy / fx`` for the sensor), the
principal point as a polynomial in the normalized zoom (degree ``min(1, steps - 1)``), radial distortion ``k1``
(OpenCV's ``r_d = r (1 + k1 r^2 + k2 r^4)`` on normalized coordinates) as a polynomial of degree
``min(2, steps - 1)``, and ``k2`` (degree ``min(1, steps - 1)``) when the data support it (a Wald test).

Residuals: for every inlier match of every overlapping pair, the symmetric transfer error in pixels: a pixel
of frame i undistorted, turned by ``R_ij = B_j^T B_i``, distorted and projected into frame j, and the
reverse. Vectorized over all matches (no loop over points), with its analytic Jacobian
(:func:`residuals_and_jacobian`); Levenberg-Marquardt on the normal equations (:func:`_solve`) with a soft-L1
loss, then a trimmed linear polish. Standard errors: the sandwich ``(J^T J)^-1 M (J^T J)^-1`` with the noise on
the detections (a keypoint matched in several pairs carries one error into all of them, :func:`_covariance`),
sigma^2 from the residuals.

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


def trim_mask(residuals) -> np.ndarray:
    """(M,) the matches whose residuals (M, 2 or 4: one transfer error, or both directions') pass the fit's trimming
    rule: ``sqrt(sum of squares / 2)`` at most 3 robust sigma (1.4826 x median, at least 0.05 px) or 2 soft-L1
    scales (:data:`LOSS_SCALE_PX`), whichever is larger. One rule for the fit and the cross-validation's held-out
    matches."""
    norm = np.sqrt(np.sum(residuals * residuals, axis=1) / 2)
    scale = max(1.4826 * float(np.median(norm)), 0.05)
    return norm <= max(3.0 * scale, 2.0 * LOSS_SCALE_PX)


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
    detection: np.ndarray = field(default=None, repr=False)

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
                   np.repeat(np.arange(len(pairs)), counts), detections(fi, X1, fj, X2))

    def subset(self, keep) -> Observations:
        """The matches where ``keep`` (M,) is True (same frames and readings)."""
        return Observations(self.X1[keep], self.X2[keep], self.fi[keep], self.fj[keep], self.pan, self.tilt,
                            self.zoom, self.steps, self.step, self.image_size, self.pair_index[keep],
                            self.detection[keep])

    @property
    def zoom_normalized(self) -> np.ndarray:
        """Zoom readings mapped to [0, 1] over the sweep's steps (0 for a single step), per frame."""
        lo, hi = self.steps[0], self.steps[-1]
        return (self.zoom - lo) / (hi - lo) if hi > lo else np.zeros_like(self.zoom)

    @property
    def center(self) -> np.ndarray:
        w, h = self.image_size
        return np.array([(w - 1) / 2.0, (h - 1) / 2.0])


def detections(fi, X1, fj, X2) -> np.ndarray:
    """(M, 2) detection ids of both ends of every match: the same pixel of the same frame is the same detection,
    whatever pair it was matched in (a keypoint detected once per frame and matched to several neighbours carries
    the same localization error into every one of those matches)."""
    keys = np.concatenate([np.column_stack([fi, X1]), np.column_stack([fj, X2])])
    _, ids = np.unique(keys, axis=0, return_inverse=True)
    return ids.reshape(2, -1).T


# ------------------------------------------------------------------------------------ the parameters
@dataclass
class Layout:
    """Where each parameter lives in the vector x, for S zoom steps and the polynomial degrees: log f per step,
    the principal point (ox, oy polynomials), k1 (with ``distortion``) and k2 (with ``k2``) polynomials, the log
    pixel aspect ratio ``log(fy / fx)`` (one for the sensor, with ``aspect``), then the five head parameters."""

    n_steps: int
    pp_degree: int
    k1_degree: int
    distortion: bool
    k2: bool = False
    aspect: bool = False
    k2_degree: int = 0

    @property
    def names(self) -> list[str]:
        out = [f"log_focal[{s}]" for s in range(self.n_steps)]
        out += [f"ox[{d}]" for d in range(self.pp_degree + 1)] + [f"oy[{d}]" for d in range(self.pp_degree + 1)]
        if self.distortion:
            out += [f"k1[{d}]" for d in range(self.k1_degree + 1)]
        if self.distortion and self.k2:
            out += [f"k2[{d}]" for d in range(self.k2_degree + 1)]
        if self.aspect:
            out.append("log_aspect")
        return out + list(HEAD_NAMES)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def split(self, x) -> dict:
        """The parameter groups of x: ``log_f`` (S,), ``ox``, ``oy``, ``k1``, ``k2`` (polynomial coefficients;
        zeros when not fitted), ``log_aspect`` (0 when square) and the head's five scalars by name."""
        names = self.names
        x = np.asarray(x)

        def group(prefix):
            idx = [k for k, n in enumerate(names) if n.startswith(prefix + "[")]
            return x[idx] if idx else np.zeros(1)

        out = {"log_f": x[:self.n_steps], "ox": group("ox"), "oy": group("oy"), "k1": group("k1"),
               "k2": group("k2"), "log_aspect": x[names.index("log_aspect")] if self.aspect else 0.0}
        out.update(zip(HEAD_NAMES, x[-5:], strict=True))
        return out


#: the head's parameters, last in x: unit scales (rad per device unit), tilt offset, tilt-axis error, base roll (rad)
HEAD_NAMES = ("pan_scale", "tilt_scale", "tilt_offset", "tilt_axis_error", "base_roll")


def _poly(coeffs, z):
    return sum(c * z ** m for m, c in enumerate(coeffs))


def frame_intrinsics(layout: Layout, x, obs: Observations):
    """Per frame: focal lengths ``(fx, fy)`` (N, 2), principal point (N, 2) and radial ``(k1, k2)`` (N, 2)."""
    p = layout.split(x)
    zn = obs.zoom_normalized
    f = np.exp(p["log_f"])[obs.step]
    F = np.column_stack([f, f * np.exp(p["log_aspect"])])
    c = obs.center + np.column_stack([_poly(p["ox"], zn), _poly(p["oy"], zn)])
    K = np.zeros((len(zn), 2))
    if layout.distortion:
        K[:, 0] = _poly(p["k1"], zn)
        if layout.k2:
            K[:, 1] = _poly(p["k2"], zn)
    return F, c, K


def frame_bases(layout: Layout, x, obs: Observations, directions) -> np.ndarray:
    """Camera-to-base rotation (N, 3, 3) of every frame from its readings."""
    p = layout.split(x)
    psi = directions[0] * p["pan_scale"] * obs.pan
    tau = p["tilt_offset"] + directions[1] * p["tilt_scale"] * obs.tilt
    return head_rotation(psi, tau, p["tilt_axis_error"], p["base_roll"])


def undistort_normalized(xy, k1, k2=None) -> np.ndarray:
    """Undistorted normalized coordinates (M, 2) of distorted ones, radial ``r_d = r (1 + k1 r^2 + k2 r^4)``
    (Newton)."""
    k2 = np.zeros_like(k1) if k2 is None else k2
    rd = np.hypot(xy[:, 0], xy[:, 1])
    r = rd.copy()
    for _ in range(UNDISTORT_ITERATIONS):  # a fixed handful of vectorized Newton steps
        r2 = r * r
        r = r - (r * (1 + r2 * (k1 + k2 * r2)) - rd) / (1 + r2 * (3 * k1 + 5 * k2 * r2))
    scale = np.where(rd > 0, r / np.where(rd > 0, rd, 1.0), 1.0)
    return xy * scale[:, None]


def _transfer(xa, Fa, ca, Ka, Fb, cb, Kb, R) -> np.ndarray:
    """Pixels of frame a (M, 2) to frame b: undistort, turn by R (M, 3, 3), distort, project. ``F`` (M, 2) the
    focal lengths (fx, fy), ``K`` (M, 2) the radial coefficients (k1, k2)."""
    n = undistort_normalized((xa - ca) / Fa, Ka[:, 0], Ka[:, 1])
    d = np.einsum("mij,mj->mi", R, np.column_stack([n, np.ones(len(n))]))
    z = np.where(np.abs(d[:, 2]) < 1e-12, 1e-12, d[:, 2])
    m = d[:, :2] / z[:, None]
    mm = np.sum(m * m, axis=1)
    return m * (1 + mm * (Kb[:, 0] + Kb[:, 1] * mm))[:, None] * Fb + cb


def _pair_rotations(layout: Layout, x, obs: Observations, directions, jacobian: bool = False):
    """``R_ij = B_j^T B_i`` per match (M, 3, 3), computed once per pair of frames; with ``jacobian`` also its
    derivatives (M, 5, 3, 3) with respect to (pan_scale, tilt_scale, tilt_offset, tilt_axis_error, base_roll)."""
    p = layout.split(x)
    n = obs.pan.size
    pairs, inverse = np.unique(obs.fi * n + obs.fj, return_inverse=True)
    i, j = pairs // n, pairs % n
    psi = directions[0] * p["pan_scale"] * obs.pan
    tau = p["tilt_offset"] + directions[1] * p["tilt_scale"] * obs.tilt
    if not jacobian:
        B = head_rotation(psi, tau, p["tilt_axis_error"], p["base_roll"])
        return (np.swapaxes(B[j], 1, 2) @ B[i])[inverse], None
    B, dB_angles = head_rotation_derivatives(psi, tau, p["tilt_axis_error"], p["base_roll"])  # d/d(psi, tau, ..)
    dB = np.stack([dB_angles[:, 0] * (directions[0] * obs.pan)[:, None, None],
                   dB_angles[:, 1] * (directions[1] * obs.tilt)[:, None, None],
                   dB_angles[:, 1], dB_angles[:, 2], dB_angles[:, 3]], axis=1)
    Bj_T = np.swapaxes(B[j], 1, 2)
    R = Bj_T @ B[i]
    dR = np.swapaxes(dB[j], 2, 3) @ B[i][:, None] + Bj_T[:, None] @ dB[i]
    return R[inverse], dR[inverse]


def _radial_derivative(v, k1, k2):
    """``d/dv [v (1 + k1 |v|^2 + k2 |v|^4)] = (1 + k1 |v|^2 + k2 |v|^4) I + (2 k1 + 4 k2 |v|^2) v v^T`` (M, 2, 2)
    and ``|v|^2`` (M,)."""
    vv = np.sum(v * v, axis=1)
    return ((1 + vv * (k1 + k2 * vv))[:, None, None] * np.eye(2)
            + (2 * k1 + 4 * k2 * vv)[:, None, None] * v[:, :, None] * v[:, None, :]), vv


def _transfer_jacobian(xa, Fa, ca, Ka, Fb, cb, Kb, R, dR) -> dict:
    """The transfer of :func:`_transfer` and its derivatives, per match: ``out`` (M, 2) and, each (M, 2, ...):
    ``log_fa``, ``log_fb``, ``log_aspect`` (both sides), ``k1a``, ``k2a``, ``k1b``, ``k2b`` (M, 2); ``ca``, ``xa``
    (M, 2, 2) (d out / d cb is the identity); ``head`` (M, 2, 5) through ``dR`` (M, 5, 3, 3).

    Chain: ``n_d = (x_a - c_a) / F_a``; ``u`` solves ``u (1 + k1 |u|^2 + k2 |u|^4) = n_d`` (so ``du/dn_d = D^-1``
    with D from :func:`_radial_derivative`, and ``du/dk1 = -D^-1 u |u|^2``, ``du/dk2 = -D^-1 u |u|^4``);
    ``p = R [u, 1]``; ``m = p_xy / p_z``; ``out = F_b m (1 + k1_b |m|^2 + k2_b |m|^4) + c_b``."""
    nd = (xa - ca) / Fa
    u = undistort_normalized(nd, Ka[:, 0], Ka[:, 1])
    D, uu = _radial_derivative(u, Ka[:, 0], Ka[:, 1])
    det = D[:, 0, 0] * D[:, 1, 1] - D[:, 0, 1] * D[:, 1, 0]
    Dinv = np.stack([np.stack([D[:, 1, 1], -D[:, 0, 1]], -1), np.stack([-D[:, 1, 0], D[:, 0, 0]], -1)], -2)
    Dinv /= det[:, None, None]
    v = np.column_stack([u, np.ones(len(u))])
    p = np.einsum("mij,mj->mi", R, v)
    z = np.where(np.abs(p[:, 2]) < 1e-12, 1e-12, p[:, 2])
    m = p[:, :2] / z[:, None]
    E, mm = _radial_derivative(m, Kb[:, 0], Kb[:, 1])
    md = m * (1 + mm * (Kb[:, 0] + Kb[:, 1] * mm))[:, None]
    dm_dp = np.zeros((len(m), 2, 3))
    dm_dp[:, 0, 0] = dm_dp[:, 1, 1] = 1 / z
    dm_dp[:, :, 2] = -m / z[:, None]
    dout_dp = Fb[:, :, None] * (E @ dm_dp)
    dout_du = dout_dp @ R[:, :, :2]
    dout_dnd = dout_du @ Dinv
    du_dk = -np.einsum("mij,mj->mi", dout_dnd, u)  # d out / d k1_a per |u|^2
    out_b = md * Fb
    return {"out": out_b + cb,
            "log_fa": -np.einsum("mij,mj->mi", dout_dnd, nd),
            "log_aspect": -dout_dnd[:, :, 1] * nd[:, 1:] + out_b * [0.0, 1.0],
            "ca": -dout_dnd / Fa[:, None, :],
            "xa": dout_dnd / Fa[:, None, :],
            "k1a": du_dk * uu[:, None], "k2a": du_dk * (uu * uu)[:, None],
            "head": np.einsum("mij,mkj->mik", dout_dp, np.einsum("mkjl,ml->mkj", dR, v)),
            "log_fb": out_b,
            "k1b": m * mm[:, None] * Fb, "k2b": m * (mm * mm)[:, None] * Fb}


def residuals_per_match(layout: Layout, x, obs: Observations, directions, X1=None, X2=None) -> np.ndarray:
    """(M, 4): forward (frame j) and backward (frame i) transfer errors of every match, pixels."""
    X1 = obs.X1 if X1 is None else X1
    X2 = obs.X2 if X2 is None else X2
    F, c, K = frame_intrinsics(layout, x, obs)
    Rij, _ = _pair_rotations(layout, x, obs, directions)
    i, j = obs.fi, obs.fj
    fwd = _transfer(X1, F[i], c[i], K[i], F[j], c[j], K[j], Rij) - X2
    bwd = _transfer(X2, F[j], c[j], K[j], F[i], c[i], K[i], np.swapaxes(Rij, 1, 2)) - X1
    return np.concatenate([fwd, bwd], axis=1)


def _fill_jacobian(Jt, rows: slice, t: dict, step_a, step_b, zn_a, zn_b, layout: Layout) -> None:
    """Write the Jacobian of one transfer direction (a to b; residual components ``rows``) into ``Jt`` (P, M, 4)
    from :func:`_transfer_jacobian`'s derivatives, columns in :class:`Layout` order: log f per step (by the frames'
    steps), the principal-point, k1 and k2 polynomial coefficients (powers of the normalized zoom), the log
    aspect, the head."""
    S, col = layout.n_steps, layout.n_steps
    for s in range(S):  # a handful of zoom steps; vectorized over the matches
        Jt[s, :, rows] = t["log_fa"] * (step_a == s)[:, None] + t["log_fb"] * (step_b == s)[:, None]
    for axis in (0, 1):  # ox then oy coefficients; d out / d c_b is the identity
        for m in range(layout.pp_degree + 1):
            Jt[col, :, rows] = t["ca"][:, :, axis] * (zn_a ** m)[:, None]
            Jt[col, :, rows.start + axis] += zn_b ** m
            col += 1
    radial = [("k1", layout.k1_degree)] if layout.distortion else []
    radial += [("k2", layout.k2_degree)] if layout.distortion and layout.k2 else []
    for name, degree in radial:
        for m in range(degree + 1):
            Jt[col, :, rows] = t[name + "a"] * (zn_a ** m)[:, None] + t[name + "b"] * (zn_b ** m)[:, None]
            col += 1
    if layout.aspect:
        Jt[col, :, rows] = t["log_aspect"]
        col += 1
    Jt[col:, :, rows] = np.moveaxis(t["head"], 2, 0)


def residuals_and_jacobian(layout: Layout, x, obs: Observations, directions):
    """The residuals (M, 4) of :func:`residuals_per_match`, their Jacobian (M, 4, P) with respect to the
    parameters x (P,) (a view of a (P, M, 4) array: ``np.moveaxis(J, 2, 0)`` is contiguous) and their
    derivatives (M, 4, 4) with respect to each match's own pixels ``(x1, y1, x2, y2)``, analytic
    (:func:`_transfer_jacobian`) and vectorized over the matches."""
    F, c, K = frame_intrinsics(layout, x, obs)
    R, dR = _pair_rotations(layout, x, obs, directions, jacobian=True)
    i, j = obs.fi, obs.fj
    fwd = _transfer_jacobian(obs.X1, F[i], c[i], K[i], F[j], c[j], K[j], R, dR)
    bwd = _transfer_jacobian(obs.X2, F[j], c[j], K[j], F[i], c[i], K[i], np.swapaxes(R, 1, 2),
                             np.swapaxes(dR, 2, 3))
    zn, M = obs.zoom_normalized, len(i)
    Jt = np.empty((len(layout.names), M, 4))  # parameter-major: each column written contiguously
    for rows, t, a, b in ((slice(0, 2), fwd, i, j), (slice(2, 4), bwd, j, i)):
        _fill_jacobian(Jt, rows, t, obs.step[a], obs.step[b], zn[a], zn[b], layout)
    J = np.moveaxis(Jt, 0, 2)  # (M, 4, P) view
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
    #: the noise model's covariance alone (``covariance`` adds the model error the residuals show: _covariance)
    noise_covariance: np.ndarray = field(repr=False, default=None)
    tracks: int = 0

    k2_test: dict | None = None

    def transfer(self, a: int, b: int, pts) -> np.ndarray:
        """Pixels ``pts`` (K, 2) of frame ``a`` where the model puts them in frame ``b`` (undistorted, turned by
        ``R_ab = B_b^T B_a`` from both frames' readings, distorted, projected); NaN where the ray points away."""
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        F, c, K = frame_intrinsics(self.layout, self.x, self.obs)
        B = frame_bases(self.layout, self.x, self.obs, self.directions)
        n = len(pts)

        def rep(v):
            return np.broadcast_to(v, (n, 2))

        R = B[b].T @ B[a]
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            out = _transfer(pts, rep(F[a]), rep(c[a]), rep(K[a]), rep(F[b]), rep(c[b]), rep(K[b]),
                            np.broadcast_to(R, (n, 3, 3)))
            ahead = (np.column_stack([undistort_normalized((pts - c[a]) / F[a], np.full(n, K[a, 0]),
                                                           np.full(n, K[a, 1])), np.ones(n)]) @ R[2]) > 1e-9
        out[~ahead] = np.nan
        return out

    def se_inflation(self) -> np.ndarray:
        """Per parameter (P,): the standard error used over the noise model's alone (1 where the residuals show no
        correlated error beyond the noise; :func:`_covariance`)."""
        if self.noise_covariance is None:
            return np.ones(len(self.x))
        return np.sqrt(np.diag(self.covariance) / np.diag(self.noise_covariance))

    def _se(self, name: str) -> float:
        k = self.layout.index(name)
        return float(np.sqrt(self.covariance[k, k]))

    @property
    def params(self) -> dict:
        return self.layout.split(self.x)

    @property
    def focal_px(self) -> np.ndarray:
        """fx per zoom step (px)."""
        return np.exp(self.params["log_f"])

    @property
    def focal_se_px(self) -> np.ndarray:
        S = self.layout.n_steps
        return self.focal_px * np.sqrt(np.diag(self.covariance)[:S])

    @property
    def aspect(self) -> float:
        """fy / fx (1 with square pixels)."""
        return float(np.exp(self.params["log_aspect"]))

    def fy_px(self) -> tuple[np.ndarray, np.ndarray]:
        """fy per zoom step and its standard error (px): ``fx`` itself with square pixels."""
        if not self.layout.aspect:
            return self.focal_px, self.focal_se_px
        S, k = self.layout.n_steps, self.layout.index("log_aspect")
        C = self.covariance
        var = np.diag(C)[:S] + C[k, k] + 2 * C[:S, k]  # var(log fx + log a)
        fy = self.focal_px * self.aspect
        return fy, fy * np.sqrt(var)

    def _step_polynomial(self, prefix: str) -> tuple[np.ndarray, np.ndarray]:
        """Values and standard errors per zoom step (S,) of the polynomial in zoom with coefficients
        ``prefix[0], prefix[1], ...`` (zeros when it is not fitted)."""
        idx = [k for k, n in enumerate(self.layout.names) if n.startswith(prefix + "[")]
        S = self.layout.n_steps
        if not idx:
            return np.zeros(S), np.zeros(S)
        zs = self.obs.steps
        zn = (zs - zs[0]) / (zs[-1] - zs[0]) if zs[-1] > zs[0] else np.zeros_like(zs)
        V = np.column_stack([zn ** m for m in range(len(idx))])
        C = self.covariance[np.ix_(idx, idx)]
        return V @ self.x[idx], np.sqrt(np.einsum("sa,ab,sb->s", V, C, V))

    def step_values(self):
        """Per zoom step: principal point (S, 2), k1 (S,), and their standard errors (S, 2), (S,)."""
        ox, ox_se = self._step_polynomial("ox")
        oy, oy_se = self._step_polynomial("oy")
        k1, k1_se = self._step_polynomial("k1")
        return (self.obs.center + np.column_stack([ox, oy]), k1, np.column_stack([ox_se, oy_se]), k1_se)

    def k2_values(self) -> tuple[np.ndarray, np.ndarray]:
        """k2 per zoom step and its standard error (zeros when k2 is not fitted)."""
        return self._step_polynomial("k2")

    @property
    def pan_scale(self) -> float:
        return float(self.params["pan_scale"])

    @property
    def tilt_scale(self) -> float:
        return float(self.params["tilt_scale"])

    @property
    def tilt_offset(self) -> float:
        return float(self.params["tilt_offset"])

    @property
    def tilt_axis_error(self) -> float:
        return float(self.params["tilt_axis_error"])

    @property
    def base_roll(self) -> float:
        return float(self.params["base_roll"])

    def se(self, name: str) -> float:
        """Standard error of a named scalar parameter (``pan_scale``, ``tilt_offset``, ...), radians."""
        return self._se(name)


def layout_for(obs: Observations, distortion: bool = True, k2: bool = False, aspect: bool = False) -> Layout:
    """The parameters for the sweep's zoom steps: pp of degree <= 1, k1 <= 2 and k2 <= 1 in zoom."""
    S = len(obs.steps)
    return Layout(S, min(1, S - 1), min(2, S - 1), bool(distortion), bool(k2) and bool(distortion), bool(aspect),
                  min(1, S - 1))


#: k2 is kept when its Wald test rejects k2 = 0 at this p-value
K2_P_VALUE = 0.01


def fit_selfcal(obs: Observations, start: Start, distortion: bool = True, progress=None, k2="auto",
                aspect: bool = False) -> SelfcalFit:
    """The joint robust fit (module docstring) from a :class:`Start`. Returns a :class:`SelfcalFit`.
    ``progress(stage, done, total)`` is called after each stage when given.

    ``k2``: ``"auto"`` (fit k2 when the data support it: :func:`_k2_decision`), True (always) or False (never);
    only with ``distortion``. ``aspect``: fit one pixel aspect ratio fy / fx for every step (default square).

    EstimationError when the fit does not converge to finite values, DegenerateDataError when the data do not
    determine every parameter (``sigma^2 (J^T J)`` singular)."""
    if k2 not in ("auto", True, False):
        raise InputError(f"k2 must be 'auto', True or False, got {k2!r}")
    _check_spread(obs)
    layout = layout_for(obs, distortion, k2=k2 is True, aspect=aspect)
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
        keep = trim_mask(robust.fun.reshape(-1, 4))
        kept = obs.subset(keep)
        fit = _polished(layout, kept, directions, robust.x, (int(keep.sum()), len(keep)), robust.nfev)
        if k2 == "auto" and distortion:
            fit = _k2_decision(fit)
    if progress:
        progress("fitting", 2, 2)
    return fit


def _polished(layout, kept, directions, x0, counts, nfev_robust) -> SelfcalFit:
    """The linear polish on the kept matches from x0, its covariance and statistics."""
    polish = _solve(layout, kept, directions, x0, loss="linear", max_nfev=100)
    x = polish.x
    if not np.all(np.isfinite(x)):
        raise EstimationError("the self-calibration diverged (non-finite parameters)")
    res, J, G = residuals_and_jacobian(layout, x, kept, directions)
    cov = _covariance(layout, x, res, J, G, kept.detection)
    rms = float(np.sqrt(np.sum(res ** 2) / (2 * len(res))))
    return SelfcalFit(layout, x, directions, cov["covariance"], kept, rms, counts[0], counts[1], cov["sigma_px"], res,
                      (nfev_robust, polish.nfev), noise_covariance=cov["noise_covariance"], tracks=cov["tracks"])


def _k2_decision(fit: SelfcalFit) -> SelfcalFit:
    """Refit with k2 (a polynomial in zoom) from ``fit`` on the same matches and keep it when the data support
    it: the Wald test of k2 = 0 with the fit's own covariance (which counts shared detections),
    ``F = k2^T C^-1 k2 / q`` against ``F(q, inf)`` (q coefficients; the residual degrees of freedom are 10^4 and
    more), kept when p < ``K2_P_VALUE``. The decision is in ``k2_test`` of the fit returned."""
    from scipy.stats import chi2

    lo = fit.layout
    hi = Layout(lo.n_steps, lo.pp_degree, lo.k1_degree, True, True, lo.aspect, lo.k2_degree)
    x1 = np.zeros(len(hi.names))
    x1[[hi.index(n) for n in lo.names]] = fit.x
    try:
        with_k2 = _polished(hi, fit.obs, fit.directions, x1, (fit.inliers, fit.matches), fit.nfev[0])
    except (DegenerateDataError, EstimationError) as exc:
        fit.k2_test = {"used": False, "reason": f"k2 not determined ({exc.reason})"}
        return fit
    idx = [hi.index(n) for n in hi.names if n.startswith("k2[")]
    k2 = with_k2.x[idx]
    wald = float(k2 @ np.linalg.solve(with_k2.covariance[np.ix_(idx, idx)], k2))
    q = len(idx)
    p = float(chi2.sf(wald, q))
    test = {"used": p < K2_P_VALUE, "F": wald / q, "dof": q, "p_value": p, "threshold_p": K2_P_VALUE}
    chosen = with_k2 if test["used"] else fit
    chosen.k2_test = test
    return chosen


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
        return r.ravel(), np.moveaxis(J, 2, 0).reshape(P, -1)  # J^T (P, 4M), no copy

    x = np.asarray(x0, dtype=np.float64).copy()
    r, Jt = fun_jac(x)
    cost, nfev, lam = _robust_cost(r, loss), 1, 1e-3
    while nfev < max_nfev:
        w = _robust_weights(r, loss)
        H = (Jt * w) @ Jt.T
        g = Jt @ (w * r)
        diag = np.where(np.diag(H) > 0, np.diag(H), 1.0)
        step = _damped_step(H, g, diag, x, fun, cost, lam, loss, max_nfev - nfev)
        nfev += step["nfev"]
        if step["x"] is None:  # no step lowers the cost: a minimum to working precision
            return _Solution(x, r, nfev, True)
        small = np.sqrt(np.sum(diag * step["dx"] ** 2)) < 1e-10 * (1e-10 + np.sqrt(np.sum(diag * x ** 2)))
        flat = cost - step["cost"] < 1e-10 * cost
        x, cost, lam = step["x"], step["cost"], max(step["lam"] / 3, 1e-12)
        r, Jt = fun_jac(x)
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


def _covariance(layout, x, res, J, G, detection) -> dict:
    """Covariance of the parameters from the residuals (M, 4), their Jacobian (M, 4, P), their derivatives (M, 4, 4)
    with respect to the pixels and the detection ids (M, 2): a sandwich ``B^-1 M B^-1`` (``B = J^T J``) whose meat
    is the larger of what the noise model predicts and what the residuals show.

    The noise model (``noise``): the noise is on the detections (sigma per coordinate, independent between
    detections), and a detection matched in several pairs moves all of their residuals: ``r = sum_d G_d e_d``, so
    ``M_noise = sigma^2 sum_d A_d A_d^T`` with ``A_d = sum_{matches m of d} J_m^T G_{m,d}`` (P x 2). With every
    detection in one match it is the per-match ``sum_m J_m^T G_m G_m^T J_m``.

    The model error (``M_data``): a real lens and a real feature detector have errors the noise model does not
    know, and they are correlated: the same scene point, detected in every frame that sees it, is located with
    the same bias wherever its texture pulls the detector (more so between zoom steps, where it is seen blurred in
    one frame and sharp in the other). The empirical sandwich clustered by scene point (``track``: the detections
    linked by matches, :func:`tracks`) measures that: ``M_data = sum_t s_t s_t^T / dof``, ``s_t = sum_{m in t}
    J_m^T r_m``. Tracks are independent under the noise model, so ``E[M_data] = M_noise`` there; the meat used is
    ``M_noise + psd(M_data - M_noise)`` (the positive part of the excess): a noise-only sweep keeps its noise
    standard errors (to the sampling of ``M_data``, a few percent with thousands of tracks), and where the residuals
    vary together more than the noise model says, the standard errors grow by what they show.

    Returns ``covariance`` (the one used), ``noise_covariance`` (the noise model's alone), ``sigma_px`` and
    ``tracks`` (their count)."""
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
    Js = Js.reshape(n, 4, -1)
    meat_noise = sigma2 * _noise_meat(Js, G, detection)
    track = tracks(detection)
    meat = _with_model_error(meat_noise, _group_sums(np.einsum("nap,na->np", Js, res), track) / np.sqrt(dof))
    unscale = np.outer(scale, scale)
    return {"covariance": bread @ meat @ bread / unscale, "noise_covariance": bread @ meat_noise @ bread / unscale,
            "sigma_px": float(np.sqrt(sigma2)), "tracks": int(track.max()) + 1 if track.size else 0}


def _noise_meat(Js, G, detection) -> np.ndarray:
    """``sum_d A_d A_d^T`` per unit noise (P, P) of :func:`_covariance` from the scaled Jacobian (M, 4, P)."""
    JG = np.einsum("nap,nab->nbp", Js, G)                              # (M, 4 pixel coordinates, P)
    per_end = np.concatenate([JG[:, 0:2], JG[:, 2:4]])                 # (2M, 2, P): end 1 then end 2
    ids = np.concatenate([detection[:, 0], detection[:, 1]])
    A = _group_sums(per_end, ids)                                      # (D, 2, P) per detection
    return np.einsum("dap,daq->pq", A, A)


def _with_model_error(meat_noise, track_scores) -> np.ndarray:
    """The meat of :func:`_covariance`: ``M_noise`` (P, P) plus the part of ``M_data = sum_t s_t s_t^T`` (the
    track scores ``s_t`` (T, P)) that exceeds it beyond its own sampling noise.

    Whitened by the noise model (``M_noise = L L^T``, ``w_t = L^-1 s_t``), ``W = sum_t w_t w_t^T`` has every
    eigenvalue 1 in expectation under the noise model, and a sum of T independent rank-one terms spreads its
    eigenvalues over the Marchenko-Pastur bulk ``[(1 - sqrt(P / T))^2, (1 + sqrt(P / T))^2]`` (T the effective
    number of tracks, Kish's ``(sum |w_t|^2)^2 / sum |w_t|^4``: a few long tracks carry most of the weight). An
    eigenvalue above the bulk's edge is an error the noise model does not explain (the standard cleaning of
    sample covariances in random-matrix theory); there the meat takes the data's value, elsewhere the noise
    model's."""
    L = np.linalg.cholesky(meat_noise)
    w = np.linalg.solve(L, track_scores.T)                             # (P, T) whitened
    q = np.sum(w * w, axis=0)
    if not np.sum(q) > 0:
        return meat_noise
    n_eff = float(np.sum(q)) ** 2 / float(np.sum(q * q))
    edge = (1 + np.sqrt(len(meat_noise) / n_eff)) ** 2
    lam, V = np.linalg.eigh(w @ w.T)
    excess = np.where(lam > edge, lam - 1, 0.0)
    return L @ (np.eye(len(lam)) + (V * excess) @ V.T) @ L.T


def _group_sums(values, ids) -> np.ndarray:
    """Sums of ``values`` (K, ...) over equal ``ids`` (K,), one row per distinct id in increasing order."""
    order = np.argsort(ids, kind="stable")
    starts = np.flatnonzero(np.r_[True, np.diff(ids[order]) != 0])
    return np.add.reduceat(values[order], starts, axis=0)


def tracks(detection) -> np.ndarray:
    """(M,) the scene point (track) of every match: the connected components of the detections (nodes) linked by
    the matches (edges, ``detection`` (M, 2)), numbered from 0 (a point detected in five frames and matched in
    their pairs is one track)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if not len(detection):
        return np.zeros(0, int)
    n = int(detection.max()) + 1
    graph = coo_matrix((np.ones(len(detection)), (detection[:, 0], detection[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    _, track = np.unique(label[detection[:, 0]], return_inverse=True)
    return track
