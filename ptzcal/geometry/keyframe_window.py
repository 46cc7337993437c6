"""Joint refinement of a window of keyframes of a rotating, zooming camera (a small bundle adjustment).

Each keyframe ``k`` has a camera-to-base rotation ``B_k`` and a focal length ``f_k`` (square pixels, principal point
``c`` shared). A set of matches ``(i, j, x_i, x_j)`` says that keyframe i's corner ``x_i`` (whole pixels, where its
patch was taken: exact) was found at ``x_j`` in keyframe j. The residual of a match is

    r = f_j (q_x, q_y) / q_z + c - x_j,    q = B_j^T B_i (K_i^-1 x_i),    K_i^-1 x_i = ((x_i - c) / f_i, 1)

and the refinement minimizes the soft-L1 cost of the residual norms over the rotations and log focal lengths of
the *free* keyframes, the others held (the first keyframe fixes the gauge: the base frame and the scale of focal
length). Perturbations are rotation vectors in the base frame, ``B_k <- R(e_k) B_k``, and ``f_k <- f_k exp(l_k)``;
with ``r_b = B_i K_i^-1 x_i`` (the ray in the base frame), ``A = P B_j^T`` and ``P = f_j / q_z [[1, 0, -u],
[0, 1, -v]]`` the derivative of the pixel in q, the Jacobian is analytic:

    dr/de_j = rows (a x r_b) of A,    dr/de_i = -dr/de_j,    dr/dl_j = f_j (u, v),
    dr/dl_i = A B_i (-(x_i - c) / f_i, 0)

Gauss-Newton, reweighted by the soft-L1 loss (iteratively reweighted least squares), then plain on the matches
within 3 robust sigmas; the covariance of the free parameters is ``sigma^2 H_ff^-1`` plus the held keyframes' own
covariance carried through the solution, ``G C_held G^T`` with ``G = H_ff^-1 H_fh`` (``H`` the Gauss-Newton
normal matrix). Vectorized over all matches: no loop over points.

>>> import numpy as np
>>> from ptzcal.geometry.rotations import base_from_camera
>>> c = np.array([320.0, 180.0])
>>> B = np.stack([base_from_camera(np.radians(p), 0.0) for p in (0.0, 8.0)])
>>> f = np.array([500.0, 520.0])
>>> x0 = np.random.default_rng(1).uniform([300, 40], [620, 320], (200, 2))
>>> x1 = project(B[1], f[1], c, rays(B[0], f[0], c, x0))
>>> m = [KeyframeMatches(0, 1, x0, x1 + np.random.default_rng(2).normal(0, 0.1, x1.shape))]
>>> B_start = np.stack([B[0], base_from_camera(np.radians(8.05), 0.0)])
>>> out = refine_window(B_start, np.array([500.0, 515.0]), c, m, free=[False, True])
>>> bool(abs(out.f[1] - 520.0) < 0.5), bool(np.degrees(np.linalg.norm(out.B[1][:, 2] - B[1][:, 2])) < 0.005)
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DegenerateDataError

#: soft-L1 scale of the residual norm (px) and the Gauss-Newton iterations: reweighted, then on the inliers
LOSS_SCALE_PX = 0.5
ROBUST_ITERATIONS, INLIER_ITERATIONS = 6, 3
#: the per-match noise is taken as at least this (px): identical images match with zero residuals
SIGMA_FLOOR_PX = 0.01
#: the error field of an image's pixels (:func:`field_columns`): a compressed video's frame is its scene moved by a
#: smooth displacement field of 0.01-0.03 px (MPEG-4 at OpenCV's default rate: measured against the uncompressed
#: render of the same pose), different in every frame, which no matching of two frames removes and more points do
#: not average down. The part of it a rotation and zoom absorb (a shift per axis, a scale and a rotation about the
#: principal point) is invisible in the residuals; the part they cannot absorb (a scale of one axis against the
#: other and a shear) is visible, and its amplitude is taken for each absorbed component, the scale's times
#: ``FIELD_ZOOM_GAIN``, an empirical constant: fitted to the keyframe links of one rendered 1280x720 MPEG-4 sweep
#: (sweeps without zoom need it as much, so it is not a property of zooming), checked on other paths and sizes of
#: the same photograph and codec; the best value depends on the resolution (about 4 at 480x270, where the SEs are
#: about 1.3x short): docs/track.md
FIELD_ZOOM_GAIN = 2.0


@dataclass
class KeyframeMatches:
    """Keyframe ``i``'s corners ``x_i`` (N, 2) found at ``x_j`` (N, 2) in keyframe ``j`` (pixels)."""

    i: int
    j: int
    x_i: np.ndarray
    x_j: np.ndarray


@dataclass
class WindowRefinement:
    """Refined rotations ``B`` (K, 3, 3) and focal lengths ``f`` (K,) px of every keyframe of the problem (held
    ``cov`` (K, 4, 4) the covariance of (base-frame rotation vector rad, log f) of each keyframe and
    ``joint`` (4K, 4K) their joint covariance (held ones: as given); ``gain`` (4F, 4H) the free keyframes' response
    to the held ones, ``delta_free = -gain delta_held`` (what carries a covariance with keyframes outside the
    problem: ``cov(free, other) = -gain cov(held, other)``); ``sigma_px`` the per-match noise, ``inliers`` the
    matches kept, ``rms_px`` their RMS residual norm."""

    B: np.ndarray
    f: np.ndarray
    cov: np.ndarray
    sigma_px: float
    inliers: int
    rms_px: float
    joint: np.ndarray | None = None
    gain: np.ndarray | None = None


def rays(B: np.ndarray, f: float, c: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Base-frame rays ``B K^-1 x`` (N, 3) of pixels ``x`` (N, 2) of a keyframe (B, f)."""
    d = np.ones((len(x), 3))
    d[:, :2] = (np.asarray(x, float) - c) / f
    return d @ np.asarray(B).T


def project(B: np.ndarray, f: float, c: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) where a keyframe (B, f) sees the base-frame rays ``r`` (N, 3)."""
    q = r @ np.asarray(B)
    return f * q[:, :2] / q[:, 2:3] + c


def refine_window(B, f, c, matches: list[KeyframeMatches], free, cov=None, loss_scale_px: float = LOSS_SCALE_PX,
                  sigma_floor_px: float = SIGMA_FLOOR_PX, coherent_px: float = 0.0,
                  field: bool = False) -> WindowRefinement:
    """Refine the free keyframes' rotations and focal lengths from ``matches`` (module docstring).

    ``B`` (K, 3, 3), ``f`` (K,) px: every keyframe the matches name (indices into these); ``free`` (K,) bool;
    ``cov``: the held keyframes' covariance of (base rotation vector, log f), (K, 4, 4) each alone or (4K, 4K)
    jointly (keyframes posed from one another are correlated: a free keyframe matched with several held ones does
    not average their common error away); default 0: exact. ``coherent_px``: the standard deviation (px, per axis)
    of an error common to all the points of one set of matches (a shift of x_j that does not average out over
    its points, such as an interpolation's phase error): its effect ``H_ff^-1 (J_e^T 1)`` is added to the free
    keyframes' covariance for each set. ``field``: each keyframe's image carries its own smooth error field
    (:func:`field_columns`; a video codec's), the same for both directions of a pair of keyframes (they do not
    average it away): its effect is added per pair, with ``coherent_px`` as the least shift.
    DegenerateDataError when a free keyframe has no match or the normal matrix is singular.
    """
    B, f = np.array(B, dtype=np.float64), np.array(f, dtype=np.float64)
    free = np.asarray(free, dtype=bool)
    K = len(f)
    joint_in = _joint(np.zeros((K, 4, 4)) if cov is None else np.asarray(cov, dtype=np.float64), K)
    pts = _stack(matches, K)
    named = np.zeros(K, bool)
    named[pts["i"]], named[pts["j"]] = True, True
    if np.any(free & ~named):
        raise DegenerateDataError(f"keyframes {np.flatnonzero(free & ~named).tolist()} have no matches to refine")
    keep = np.ones(len(pts["i"]), bool)
    for robust, n_it in ((True, ROBUST_ITERATIONS), (False, INLIER_ITERATIONS)):
        for _ in range(n_it):
            res, J = _residuals(B, f, c, pts, keep)
            w = _soft_l1_weights(res, loss_scale_px) if robust else np.ones(len(res))
            H, g = _normal_equations(J, res, w, pts, keep, K)
            step = _solve_free(H, g, free)
            _apply(B, f, step, free)
            if float(step @ step) < 1e-20:
                break
        if robust:
            res, _ = _residuals(B, f, c, pts, keep)
            norm = np.hypot(res[:, 0], res[:, 1])
            keep = norm <= max(3.0 * 1.4826 * float(np.median(norm)), 3.0 * loss_scale_px)
    res, J = _residuals(B, f, c, pts, keep)
    H, _ = _normal_equations(J, res, np.ones(len(res)), pts, keep, K)
    if field:
        shifts = _field_shift_columns(J, res, pts, keep, K, c, coherent_px, sigma_floor_px)
    else:
        shifts = [coherent_px * m for m in _common_shift_columns(J, pts, keep, K)] if coherent_px > 0 else []
    r = res[keep].ravel()
    dof = max(r.size - 4 * int(free.sum()), 1)
    sigma = max(float(np.sqrt(r @ r / dof)), sigma_floor_px)
    joint, gain = _covariance(H, free, joint_in, sigma, shifts)
    blocks = np.stack([joint[4 * k:4 * k + 4, 4 * k:4 * k + 4] for k in range(K)])
    return WindowRefinement(B, f, blocks, sigma, int(keep.sum()), float(np.sqrt(r @ r / max(keep.sum(), 1))),
                            joint, gain)


def _joint(cov, K) -> np.ndarray:
    """(4K, 4K) joint covariance from (K, 4, 4) blocks (uncorrelated) or as given."""
    if cov.shape == (4 * K, 4 * K):
        return cov.copy()
    if cov.shape != (K, 4, 4):
        raise ValueError(f"cov must be ({K}, 4, 4) or ({4 * K}, {4 * K}), got {cov.shape}")
    out = np.zeros((4 * K, 4 * K))
    for k in range(K):
        out[4 * k:4 * k + 4, 4 * k:4 * k + 4] = cov[k]
    return out


def _stack(matches, K) -> dict:
    """The matches as flat arrays: keyframe indices ``i``, ``j`` per point and the pixels."""
    if not matches:
        raise DegenerateDataError("no keyframe matches to refine")
    i = np.concatenate([np.full(len(m.x_i), m.i) for m in matches])
    j = np.concatenate([np.full(len(m.x_i), m.j) for m in matches])
    if np.any((i < 0) | (i >= K) | (j < 0) | (j >= K) | (i == j)):
        raise DegenerateDataError("a match names a keyframe outside the window, or links a keyframe to itself")
    bounds = np.cumsum([0] + [len(m.x_i) for m in matches])
    return {"i": i, "j": j, "x_i": np.concatenate([m.x_i for m in matches]).astype(np.float64),
            "x_j": np.concatenate([m.x_j for m in matches]).astype(np.float64),
            "edges": [(m.i, m.j, bounds[n], bounds[n + 1]) for n, m in enumerate(matches)]}


def _residuals(B, f, c, pts, keep):
    """Residuals (N, 2) px of every match and the Jacobian (N, 2, 8) of the kept ones in
    ``(e_i, l_i, e_j, l_j)`` (module docstring; zero rows for the others)."""
    i, j = pts["i"], pts["j"]
    fi, fj = f[i], f[j]
    d = np.ones((len(i), 3))
    d[:, :2] = (pts["x_i"] - c) / fi[:, None]
    Bi, BjT = B[i], B[j].transpose(0, 2, 1)
    rb = (Bi @ d[:, :, None])[:, :, 0]                             # base-frame rays
    q = (BjT @ rb[:, :, None])[:, :, 0]                            # in keyframe j's camera: B_j^T r_b
    u, v = q[:, 0] / q[:, 2], q[:, 1] / q[:, 2]
    res = np.stack([fj * u + c[0] - pts["x_j"][:, 0], fj * v + c[1] - pts["x_j"][:, 1]], axis=1)
    P = np.zeros((len(i), 2, 3))
    s = fj / q[:, 2]
    P[:, 0, 0], P[:, 0, 2], P[:, 1, 1], P[:, 1, 2] = s, -s * u, s, -s * v
    A = P @ BjT
    J = np.zeros((len(i), 2, 8))
    J[:, :, 4:7] = np.cross(A, rb[:, None, :])                     # rows a x r_b
    J[:, :, 0:3] = -J[:, :, 4:7]
    J[:, :, 7] = res + pts["x_j"] - c                              # f_j (u, v)
    dl = np.zeros_like(d)
    dl[:, :2] = -d[:, :2]
    J[:, :, 3] = (A @ (Bi @ dl[:, :, None]))[:, :, 0]
    J[~keep] = 0.0
    return res, J


def _soft_l1_weights(res, scale):
    return 1.0 / np.sqrt(1.0 + (res[:, 0] ** 2 + res[:, 1] ** 2) / scale ** 2)


def _normal_equations(J, res, w, pts, keep, K):
    """``H = J^T W J`` (4K, 4K) and ``g = J^T W r`` (4K) over the kept matches: one (8, 8) product per set of
    matches (a keyframe pair), added into the pair's blocks."""
    wk = np.repeat(np.where(keep, w, 0.0), 2)
    Jf, rf = J.reshape(-1, 8), res.ravel()
    H = np.zeros((4 * K, 4 * K))
    g = np.zeros(4 * K)
    for i, j, a, b in pts["edges"]:
        Je, we = Jf[2 * a:2 * b], wk[2 * a:2 * b]
        cols = np.r_[4 * i:4 * i + 4, 4 * j:4 * j + 4]
        H[np.ix_(cols, cols)] += Je.T @ (Je * we[:, None])
        g[cols] += Je.T @ (we * rf[2 * a:2 * b])
    return H, g


def _common_shift_columns(J, pts, keep, K) -> list[np.ndarray]:
    """Per set of matches, ``J_e^T S`` (4K, 2): the gradient of a shift common to all its kept points (x, y)."""
    out = []
    Jk = np.where(keep[:, None, None], J, 0.0)
    for i, j, a, b in pts["edges"]:
        m = np.zeros((4 * K, 2))
        s = Jk[a:b].sum(axis=0).T                                  # (8, 2): summed over the points
        m[4 * i:4 * i + 4], m[4 * j:4 * j + 4] = s[:4], s[4:]
        out.append(m)
    return out


def field_amplitude(res, x, c, floor_px: float = SIGMA_FLOOR_PX) -> float:
    """Amplitude (px at the image's edge, ``|x - c| = c_x``) of the smooth error field of one set of matches that a
    rotation and zoom cannot absorb: the residuals ``res`` (N, 2) at the measured pixels ``x`` (N, 2) fitted by an
    affine field per axis (least squares), and the RMS of its two linear components a rotation and zoom do not
    have, ``(s_x - s_y) / sqrt 2`` and the shear ``(h_xy + h_yx) / sqrt 2``, less their noise variance (the
    affine fit's residual variance, at least ``floor_px^2``, through ``(X^T X)^-1``); 0 below the noise. (A
    quadratic field fitted on a keyframe pair's overlap, a strip of the image, made the linear terms unstable:
    amplitudes of 0.1-0.45 px on the benchmark's links against 0.01-0.03 affine.)"""
    xn = (np.asarray(x, dtype=np.float64) - c) / c[0]
    X = np.c_[np.ones(len(xn)), xn]
    if len(X) < 2 * X.shape[1]:
        return 0.0
    try:
        XtX_inv = np.linalg.inv(X.T @ X)
    except np.linalg.LinAlgError:
        return 0.0
    beta = XtX_inv @ (X.T @ res)                                   # (3, 2): per axis
    e = res - X @ beta
    s2 = max(float((e ** 2).sum()) / max(2 * len(X) - 2 * X.shape[1], 1), floor_px ** 2)
    noise = s2 * (XtX_inv[1, 1] + XtX_inv[2, 2]) / 2
    visible = np.array([beta[1, 0] - beta[2, 1], beta[2, 0] + beta[1, 1]]) / np.sqrt(2)
    return float(np.sqrt(max(float(np.mean(visible ** 2)) - noise, 0.0)))


def _smooth_field_basis(J, x, c):
    """``J^T`` (P, 4) of the field components a rotation and zoom absorb, at the pixels x (N, 2): shift x, shift y,
    scale ``(x - c) / (c_x sqrt 2)`` and rotation ``(-(y - c_y), x - c_x) / (c_x sqrt 2)``."""
    xn = (np.asarray(x) - c) / (c[0] * np.sqrt(2))
    return np.stack([J[:, 0].sum(axis=0), J[:, 1].sum(axis=0),
                     (J[:, 0] * xn[:, 0:1] + J[:, 1] * xn[:, 1:2]).sum(axis=0),
                     (J[:, 1] * xn[:, 0:1] - J[:, 0] * xn[:, 1:2]).sum(axis=0)], axis=1)


def _field_sd(amplitude: float, coherent_px: float) -> np.ndarray:
    """Standard deviations (4,) of the absorbed components (:func:`_smooth_field_basis`) for a visible amplitude."""
    shift = np.sqrt(coherent_px ** 2 + amplitude ** 2)
    return np.array([shift, shift, FIELD_ZOOM_GAIN * amplitude, amplitude])


def field_columns(J, res, x, c, coherent_px: float = 0.0, floor_px: float = SIGMA_FLOOR_PX) -> np.ndarray:
    """The effect of one set of matches' error field on a fit: columns ``S`` (P, 4) with the added covariance
    ``A S S^T A`` (``A`` the inverse normal matrix). ``J`` (N, 2, P) the Jacobian of the residuals ``res`` (N, 2) at
    the solution, ``x`` (N, 2) the measured pixels, ``c`` the principal point: the components a rotation and zoom
    absorb (:func:`_smooth_field_basis`), each of the visible amplitude :func:`field_amplitude` (the scale's times
    ``FIELD_ZOOM_GAIN``; the shifts at least ``coherent_px``)."""
    J = np.asarray(J, dtype=np.float64)
    return _smooth_field_basis(J, x, c) * _field_sd(field_amplitude(res, x, c, floor_px), coherent_px)


def _field_shift_columns(J, res, pts, keep, K, c, coherent_px, floor_px) -> list[np.ndarray]:
    """The matches' error fields as columns (4K, 4) for :func:`_covariance`, per pair of keyframes: the absorbed
    part of each image's field over their overlap (:func:`field_columns`), the same in both directions of the
    pair (they do not average it away): ``+J^T basis(x_j)`` where the image is j, ``-J^T basis(x_i)`` where it is
    i (its corners' error moves their matches the other way: the map between the two images taken as the
    identity locally, within its zoom ratio), both in that image's pixels. A set's amplitude is
    that of its two images together, so each image's is ``sqrt(mean a^2 / 2)`` over the pair's sets. (One image's
    field over its overlaps with different keyframes is not taken as one: it varies across the image.)"""
    smooth, var = {}, {}
    for i, j, a, b in pts["edges"]:
        k = np.flatnonzero(keep[a:b]) + a
        if len(k) < 3:
            continue
        cols = np.r_[4 * i:4 * i + 4, 4 * j:4 * j + 4]
        pair = (min(i, j), max(i, j))
        for n, x, sign in ((j, pts["x_j"][k], 1.0), (i, pts["x_i"][k], -1.0)):
            m = smooth.setdefault((n, pair), np.zeros((4 * K, 4)))
            m[cols] += sign * _smooth_field_basis(J[k], x, c)
        var.setdefault(pair, []).append(field_amplitude(res[k], pts["x_j"][k], c, floor_px) ** 2 / 2)
    return [m * _field_sd(float(np.sqrt(np.mean(var[pair]))), coherent_px / np.sqrt(2))
            for (n, pair), m in smooth.items()]


def _free_columns(free):
    return np.flatnonzero(np.repeat(free, 4))


def _solve_free(H, g, free):
    """The Gauss-Newton step (4 per free keyframe, in order) of the free block."""
    idx = _free_columns(free)
    try:
        return -np.linalg.solve(H[np.ix_(idx, idx)], g[idx])
    except np.linalg.LinAlgError as exc:
        raise DegenerateDataError("the keyframes' rotations and focal lengths are not determined by their matches"
                                  ) from exc


def _apply(B, f, step, free):
    from .rotations import rotation_from_rotvec

    for n, k in enumerate(np.flatnonzero(free)):
        e, dl = step[4 * n:4 * n + 3], step[4 * n + 3]
        B[k] = rotation_from_rotvec(e) @ B[k]
        f[k] *= float(np.exp(dl))


def _covariance(H, free, joint_in, sigma, shifts=()) -> tuple[np.ndarray, np.ndarray]:
    """Joint covariance after the refinement and the gain ``G = H_ff^-1 H_fh``: free ``sigma^2 H_ff^-1 +
    G C_hh G^T`` plus, per block ``m`` (4K, M) of common shifts (each column scaled by its standard deviation),
    ``H_ff^-1 m m^T H_ff^-1``;
    free-held ``-G C_hh`` (``delta_free = -G delta_held``), held as given."""
    fi, hi = _free_columns(free), _free_columns(~free)
    Hff_inv = np.linalg.inv(H[np.ix_(fi, fi)])
    G = Hff_inv @ H[np.ix_(fi, hi)]
    C_hh = joint_in[np.ix_(hi, hi)]
    out = joint_in.copy()
    C_ff = sigma ** 2 * Hff_inv + G @ C_hh @ G.T
    for m in shifts:
        a = Hff_inv @ m[fi]
        C_ff += a @ a.T
    out[np.ix_(fi, fi)] = C_ff
    out[np.ix_(fi, hi)] = -G @ C_hh
    out[np.ix_(hi, fi)] = out[np.ix_(fi, hi)].T
    return out, G


__all__ = ["KeyframeMatches", "WindowRefinement", "field_amplitude", "field_columns", "project", "rays",
           "refine_window"]
