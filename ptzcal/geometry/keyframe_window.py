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
                  sigma_floor_px: float = SIGMA_FLOOR_PX, coherent_px: float = 0.0) -> WindowRefinement:
    """Refine the free keyframes' rotations and focal lengths from ``matches`` (module docstring).

    ``B`` (K, 3, 3), ``f`` (K,) px: every keyframe the matches name (indices into these); ``free`` (K,) bool;
    ``cov``: the held keyframes' covariance of (base rotation vector, log f), (K, 4, 4) each alone or (4K, 4K)
    jointly (keyframes posed from one another are correlated: a free keyframe matched with several held ones does
    not average their common error away); default 0: exact. ``coherent_px``: the standard deviation (px, per axis)
    of an error common to all the points of one set of matches (a shift of x_j that does not average out over
    its points, such as an interpolation's phase error): its effect ``H_ff^-1 (J_e^T 1)`` is added to the free
    keyframes' covariance for each set.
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
    shifts = _common_shift_columns(J, pts, keep, K) if coherent_px > 0 else []
    r = res[keep].ravel()
    dof = max(r.size - 4 * int(free.sum()), 1)
    sigma = max(float(np.sqrt(r @ r / dof)), sigma_floor_px)
    joint, gain = _covariance(H, free, joint_in, sigma, [coherent_px * m for m in shifts])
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
    G C_hh G^T`` plus, per common shift ``m`` (4K, 2, scaled by its standard deviation), ``H_ff^-1 m m^T H_ff^-1``;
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


__all__ = ["KeyframeMatches", "WindowRefinement", "project", "rays", "refine_window"]
