"""The 3x4 camera matrix from 3D points and their pixels: DLT, refinement, RANSAC (docs/estimate.md).

Model: ``s [u v 1]^T = P [X Y Z 1]^T`` with ``P = K [R | T]`` (OpenCV frame, ``X_cam = R X + T``).
Each correspondence gives two linear equations in the 12 entries of P::

    p1 . Xh - u (p3 . Xh) = 0,    p2 . Xh - v (p3 . Xh) = 0,    Xh = [X, Y, Z, 1]

Solvers:

- :func:`dlt_pinv`: the textbook pseudo-inverse, ``a34 = 1`` and a least-squares solve of the
  2n x 11 system. Fails when the world origin is near the camera's principal plane (true a34 ~ 0).
- :func:`dlt_normalized`: Hartley-normalized homogeneous DLT. The 12 x 12 normal matrix ``A^T A`` is
  formed directly from four 4 x 4 moment sums of the normalized points (``A`` is never built), and its
  eigenvector of the smallest eigenvalue is the solution: the same answer as the SVD of A, far faster.
- :func:`estimate`: either solver, then (by default) Levenberg-Marquardt on the reprojection error over
  fx, fy, ox, oy, (skew), rotation and translation, with standard errors ``sigma^2 (J^T J)^-1``,
  ``sigma^2 = SSR / (2n - p)`` (Hartley and Zisserman, *Multiple View Geometry*, 2nd ed., 7.2 and 5.2).
  Optional RANSAC over 6-point minimal samples.

Example
-------
>>> from ptzcal.synth.rig import make_rig
>>> rig = make_rig(1, n_points=40, noise_px=0.0)
>>> est = estimate(rig.world, rig.image)
>>> bool(est.rms_px < 1e-6), est.method, est.refined
(True, 'dlt', True)
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy import special

from ..errors import DegenerateDataError, EstimationError, InputError, PtzcalWarning
from .camera import Intrinsics
from .decompose import decompose
from .limits import MAX_PIXEL_PX, MAX_WORLD_UNITS, MIN_WORLD_SPAN
from .rotations import rotation_from_rotvec
from .validate import as_choice, as_count, as_finite, as_matrix, as_points, as_positive, as_rng

#: image points closer together than this (px, from their centroid) cannot determine a camera
MIN_IMAGE_SPAN_PX = 1e-9
#: pixel coordinates beyond this magnitude are refused (one limit for every module: geometry/limits.py)
MAX_PIXEL = MAX_PIXEL_PX

METHODS = ("dlt", "pinv")
MIN_POINTS = 6
#: relative singular value of the centred world points under which they count as coplanar/collinear
PLANAR_TOL = 1e-6
#: |a34| / RMS point depth under which the pinv method (a34 = 1) is declared unreliable
A34_WARN = 0.05
#: level of the F test of zero skew against free skew (:func:`zero_skew_test`): the false-alarm rate on a
#: camera whose skew is zero
SKEW_TEST_LEVEL = 0.05
#: reprojection errors below this (px) are rounding, not pixel noise: the noise-model tests (zero skew, a
#: stand-out point) say nothing about a fit this exact
EXACT_FIT_PX = 1e-6
#: how many of the largest reprojection errors a result lists (``worst_points``)
WORST_POINTS = 5
#: family-wise false-alarm rate of the stand-out point warning (a warning, so rare on clean data: 0 of 300
#: clean 20-point rigs), and the fewest inliers it needs
STAND_OUT_LEVEL = 0.001
STAND_OUT_MIN_POINTS = 12


# --------------------------------------------------------------------------------------------------
# input checks
# --------------------------------------------------------------------------------------------------

def check_correspondences(world, image, min_points: int = MIN_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Validate world (N, 3) and image (N, 2) points for a DLT; return float64 arrays.

    Raises InputError for wrong shapes, N < 6, non-finite values or mismatched counts, and
    DegenerateDataError for duplicated world points and (nearly) coplanar or collinear world points
    (the singular values of the centred world points, relative to the largest, below 1e-6).

    >>> check_correspondences(np.zeros((5, 3)), np.zeros((5, 2)))
    Traceback (most recent call last):
    ...
    ptzcal.errors.InputError: image points must have shape (N, 2) with N >= 6, got (5, 2)
    """
    image = as_points(image, 2, "image points", min_points)
    world = as_points(world, 3, "world points", min_points)
    if world.shape[0] != image.shape[0]:
        raise InputError(f"world points ({world.shape[0]}) and image points ({image.shape[0]}) "
                         "must have the same count")
    if _max_abs(image) > MAX_PIXEL:  # the row-wise search only when it fails
        i = int(np.flatnonzero(np.abs(image).max(axis=1) > MAX_PIXEL)[0])
        raise InputError(f"image point at row {i} is ({image[i, 0]:g}, {image[i, 1]:g}): pixel coordinates must be "
                         f"within {MAX_PIXEL:g}")
    _check_duplicates(world)
    image_span = _max_distance_from(image, _mean_rows(image))
    if not image_span > MIN_IMAGE_SPAN_PX:
        raise DegenerateDataError(f"all image points lie within {image_span:.3g} px of their centroid: the DLT "
                                  "system is rank deficient (the points do not determine the camera)")
    cw = _mean_rows(world)
    span = _max_distance_from(world, cw)
    if not MIN_WORLD_SPAN <= span <= MAX_WORLD_UNITS:  # squares of the coordinates would under- or overflow
        raise InputError(f"world points span {span:.3g} units: give them in a unit where they span "
                         f"{MIN_WORLD_SPAN:g} to {MAX_WORLD_UNITS:g}")
    if _max_abs(world) > MAX_WORLD_UNITS:
        i = int(np.flatnonzero(np.abs(world).max(axis=1) > MAX_WORLD_UNITS)[0])
        raise InputError(f"world point at row {i} is {world[i].tolist()}: give world points in a unit where they are "
                         f"within {MAX_WORLD_UNITS:g}")
    # singular values of the centred points from the 3 x 3 scatter matrix (cheap for large N)
    centred = world - cw
    s = np.sqrt(np.clip(np.linalg.eigvalsh(centred.T @ centred), 0, None))[::-1]
    if s[1] <= PLANAR_TOL * s[0]:
        raise DegenerateDataError("world points are collinear: a camera matrix needs points spread in 3D "
                                  f"(singular values of the centred points {_fmt(s)})")
    if s[2] <= PLANAR_TOL * s[0]:
        raise DegenerateDataError("world points are coplanar: a single-view DLT needs non-coplanar points "
                                  f"(singular values of the centred points {_fmt(s)}); "
                                  "use a planar calibration (ptzcal calibrate) for planar targets")
    return world, image


def _check_duplicates(world: np.ndarray) -> None:
    """DegenerateDataError naming the first duplicated world point. Sorting by X alone finds the rows
    that share an X value; only those (usually none) go through the full row-wise comparison."""
    x = world[:, 0]
    xs = np.sort(x)
    tied = xs[1:] == xs[:-1]
    if not tied.any():
        return
    cand = np.flatnonzero(np.isin(x, xs[1:][tied]))
    _, first, inverse, counts = np.unique(world[cand], axis=0, return_index=True, return_inverse=True,
                                          return_counts=True)
    inverse = inverse.ravel()
    dup = np.flatnonzero((counts[inverse] > 1) & (np.arange(cand.size) != first[inverse]))
    if dup.size:
        row, orig = int(cand[dup[0]]), int(cand[first[inverse[dup[0]]]])
        raise DegenerateDataError(f"world point at row {row} duplicates row {orig} "
                                  f"({np.count_nonzero(counts > 1)} duplicated point(s)); remove duplicates")


def _max_abs(a: np.ndarray) -> float:
    """``np.abs(a).max()`` without the temporary: the larger of ``max(a)`` and ``-min(a)``."""
    return max(float(a.max()), -float(a.min()))


def _max_distance_from(a: np.ndarray, c: np.ndarray) -> float:
    """``max |a - c|`` over all entries of a thin (N, k) array, from each column's max and min (rounding is
    monotone, so ``max_i (a_ik - c_k) = max_i a_ik - c_k`` exactly): no (N, k) temporary."""
    cols = (a[:, k] for k in range(a.shape[1]))  # k columns, not a loop over points
    return max(max(float(col.max()) - ck, ck - float(col.min())) for col, ck in zip(cols, c.tolist(), strict=True))


def _mean_rows(a: np.ndarray) -> np.ndarray:
    """Column means of a thin (N, k) array as one BLAS matrix-vector product (``a.mean(axis=0)`` is a
    slow strided reduction for small k)."""
    return np.full(a.shape[0], 1.0 / a.shape[0]) @ a


def _fmt(s) -> str:
    return "[" + ", ".join(f"{v:.3g}" for v in s) + "]"


# --------------------------------------------------------------------------------------------------
# linear solvers
# --------------------------------------------------------------------------------------------------

def homogeneous(world: np.ndarray) -> np.ndarray:
    """(N, 3) -> (N, 4) with a column of ones."""
    world = as_points(world, 3, "world points")
    return np.hstack([world, np.ones((world.shape[0], 1))])


def normalization_2d(image: np.ndarray) -> np.ndarray:
    """Hartley's similarity (3 x 3) moving the centroid to 0 and the mean distance to sqrt(2)."""
    image = as_points(image, 2, "image points")
    with np.errstate(over="ignore", invalid="ignore"):
        c = image.mean(axis=0)
        d = np.hypot(image[:, 0] - c[0], image[:, 1] - c[1]).mean()
    if not (np.isfinite(c).all() and np.isfinite(d)):
        raise InputError("image points too large to normalize: their spread overflows float64")
    s = np.sqrt(2.0) / d if d > 0 else 1.0
    return np.array([[s, 0.0, -s * c[0]], [0.0, s, -s * c[1]], [0.0, 0.0, 1.0]])


def normalization_3d(world: np.ndarray) -> np.ndarray:
    """Hartley's similarity (4 x 4) moving the centroid to 0 and the mean distance to sqrt(3)."""
    world = as_points(world, 3, "world points")
    with np.errstate(over="ignore", invalid="ignore"):
        c = world.mean(axis=0)
        d = np.sqrt((world[:, 0] - c[0]) ** 2 + (world[:, 1] - c[1]) ** 2 + (world[:, 2] - c[2]) ** 2).mean()
    if not (np.isfinite(c).all() and np.isfinite(d)):
        raise InputError("world points too large to normalize: their spread overflows float64")
    s = np.sqrt(3.0) / d if d > 0 else 1.0
    U = np.eye(4) * s
    U[3, 3] = 1.0
    U[:3, 3] = -s * c
    return U


def _normalized_columns(world: np.ndarray, U: np.ndarray) -> np.ndarray:
    """``(U [X Y Z 1]^T)`` for every point as a contiguous (4, N) array (no (N x 4)(4 x 4) product,
    which numpy runs slowly for such thin matrices)."""
    Xt = np.empty((4, world.shape[0]))
    for k in range(3):  # three coordinate columns
        np.multiply(world[:, k], U[k, k], out=Xt[k])
        Xt[k] += U[k, 3]
    Xt[3] = 1.0
    return Xt


BLOCK = 1 << 15  # points per block: the block's temporaries stay in cache


def _normalized_normal_matrix(world: np.ndarray, image: np.ndarray):
    """``A_n^T A_n`` of the Hartley-normalized system and the normalizations (T, U), in two passes, A never built.

    With rows ``[Xh, 0, -u Xh]`` and ``[0, Xh, -v Xh]`` of A and ``S_w = sum_i w_i Xh_i Xh_i^T``::

        A^T A = [[S_1,   0,    -S_u      ],
                 [0,     S_1,  -S_v      ],
                 [-S_u, -S_v,  S_(u2+v2) ]]

    Pass 1: centroids. Pass 2 (blocks of :data:`BLOCK` points): mean distances and the moment sums of
    the *centred* points. Hartley's scale factors are applied afterwards, exactly, to the 12 x 12 result
    (``S_n = D S D`` with ``D = diag(s, s, s, 1)``; the pixel weights scale by s_i and s_i^2): centring is
    what matters for conditioning, and it happens before any summation.
    """
    n = world.shape[0]
    cw, ci = _mean_rows(world), _mean_rows(image)
    S = np.zeros((16, 4))
    dw = di = 0.0
    for a in range(0, n, BLOCK):  # a loop over blocks, each fully vectorized
        Xt = np.empty((4, min(BLOCK, n - a)))
        np.subtract(world[a:a + BLOCK].T, cw[:, None], out=Xt[:3])
        Xt[3] = 1.0
        uc = image[a:a + BLOCK, 0] - ci[0]
        vc = image[a:a + BLOCK, 1] - ci[1]
        r2 = uc * uc + vc * vc
        dw += np.sqrt(np.einsum("ij,ij->j", Xt[:3], Xt[:3])).sum()
        di += np.sqrt(r2).sum()
        XtT = Xt.T
        S[0:4] += Xt @ XtT
        S[4:8] += (Xt * uc) @ XtT
        S[8:12] += (Xt * vc) @ XtT
        S[12:16] += (Xt * r2) @ XtT
    sw = np.sqrt(3.0) / (dw / n) if dw > 0 else 1.0
    si = np.sqrt(2.0) / (di / n) if di > 0 else 1.0
    D = np.array([sw, sw, sw, 1.0])
    DD = np.outer(D, D)
    S1, Su, Sv, Sr = DD * S[0:4], si * DD * S[4:8], si * DD * S[8:12], si * si * DD * S[12:16]
    Z = np.zeros((4, 4))
    AtA = np.block([[S1, Z, -Su], [Z, S1, -Sv], [-Su, -Sv, Sr]])
    T = np.array([[si, 0.0, -si * ci[0]], [0.0, si, -si * ci[1]], [0.0, 0.0, 1.0]])
    U = np.diag(D)
    U[:3, 3] = -sw * cw
    return AtA, T, U


def dlt_normalized(world, image, *, check: bool = True) -> np.ndarray:
    """Normalized homogeneous DLT (Hartley): the 3 x 4 camera matrix, scaled by :func:`normalize_camera_matrix`.

    ``P = T^-1 P_n U`` where ``P_n`` minimizes ``||A_n p||`` with ``||p|| = 1`` for the normalized points:
    the eigenvector of the smallest eigenvalue of ``A_n^T A_n`` (:func:`_normalized_normal_matrix`). Raises
    DegenerateDataError when the system is rank deficient (more than one null vector).

    >>> from ptzcal.synth.rig import make_rig
    >>> rig = make_rig(3, n_points=20, noise_px=0.0)
    >>> P = dlt_normalized(rig.world, rig.image)
    >>> bool(np.allclose(P, rig.P, atol=1e-8))
    True
    """
    if check:
        world, image = check_correspondences(world, image)
    AtA, T, U = _normalized_normal_matrix(world, image)
    w, V = np.linalg.eigh(AtA)
    if w[1] <= 1e-12 * max(w[-1], 1e-300):
        raise DegenerateDataError("the DLT system is rank deficient (more than one camera matrix fits the "
                                  "points exactly): the points do not determine the camera")
    Pn = V[:, 0].reshape(3, 4)
    P = np.linalg.solve(T, Pn) @ U
    return normalize_camera_matrix(P, world)


def dlt_svd(world, image, *, check: bool = True) -> np.ndarray:
    """The textbook normalized DLT: build the 2n x 12 matrix ``A_n`` and take its SVD.

    The same estimate as :func:`dlt_normalized` (which never builds ``A_n``), kept as the reference
    that tests compare against and the baseline that the benchmarks time. O(n) memory of 24 n floats.
    """
    if check:
        world, image = check_correspondences(world, image)
    T = normalization_2d(image)
    U = normalization_3d(world)
    Xn = homogeneous(world) @ U.T
    xn = image * T[0, 0] + T[:2, 2]
    n = world.shape[0]
    A = np.zeros((2 * n, 12))
    A[0::2, 0:4] = Xn
    A[1::2, 4:8] = Xn
    A[0::2, 8:] = -xn[:, :1] * Xn
    A[1::2, 8:] = -xn[:, 1:] * Xn
    p = np.linalg.svd(A, full_matrices=False)[2][-1]
    return normalize_camera_matrix(np.linalg.solve(T, p.reshape(3, 4)) @ U, world)


def dlt_pinv(world, image, *, check: bool = True) -> np.ndarray:
    """Textbook pseudo-inverse DLT with ``a34 = 1``: least squares of the 2n x 11 system ``D q = r``.

    Rows ``[X Y Z 1 0 0 0 0 -uX -uY -uZ] q = u`` and ``[0 0 0 0 X Y Z 1 -vX -vY -vZ] q = v``,
    solved stably (``np.linalg.lstsq``, i.e. ``q = (D^T D)^-1 D^T r`` without forming ``D^T D``).
    Unreliable when the world origin is near the camera's principal plane (see :func:`estimate`).
    Returns P scaled by :func:`normalize_camera_matrix`.
    """
    if check:
        world, image = check_correspondences(world, image)
    n = world.shape[0]
    Xh = homogeneous(world)
    D = np.zeros((2 * n, 11))
    D[0::2, 0:4] = Xh
    D[1::2, 4:8] = Xh
    D[0::2, 8:11] = -image[:, :1] * world
    D[1::2, 8:11] = -image[:, 1:] * world
    r = image.reshape(-1)
    q, _, rank, _ = np.linalg.lstsq(D, r, rcond=None)
    if rank < 11:
        raise DegenerateDataError(f"the pinv DLT system has rank {rank} < 11: the points do not determine "
                                  "the camera")
    P = np.append(q, 1.0).reshape(3, 4)
    return normalize_camera_matrix(P, world)


def normalize_camera_matrix(P, world=None) -> np.ndarray:
    """Scale P so that ``||P[2, :3]|| = 1`` and the points (or the world origin) have positive depth.

    The depth of a point is then ``P[2] . [X, Y, Z, 1]`` in world units. Without ``world`` the sign
    makes ``det(P[:, :3]) > 0``.
    """
    P = as_matrix(P, (3, 4), "camera matrix")
    if world is not None:
        world = as_points(world, 3, "world points")
    n = np.linalg.norm(P[2, :3])
    if not np.isfinite(n) or n == 0:
        raise EstimationError("the estimated camera matrix has a zero third row (no finite solution)")
    P = P / n
    if world is not None:
        # the depth is linear in X: the centroid's depth is the mean depth of the points
        sign = np.sign(_mean_rows(np.asarray(world, dtype=np.float64)) @ P[2, :3] + P[2, 3])
    else:
        sign = np.sign(np.linalg.det(P[:, :3]))
    return P * (sign if sign != 0 else 1.0)


def reprojection_errors(P, world, image) -> np.ndarray:
    """Euclidean reprojection error (px) of each point, shape (N,): ``|| pi(P Xh_i) - x_i ||``.

    Points on the camera's principal plane (zero depth) get ``inf``, never NaN. InputError for wrong
    shapes, non-finite values or mismatched counts.
    """
    P = as_matrix(P, (3, 4), "camera matrix")
    world = as_points(world, 3, "world points", min_count=0)
    image = as_points(image, 2, "image points", min_count=0)
    if world.shape[0] != image.shape[0]:
        raise InputError(f"world points ({world.shape[0]}) and image points ({image.shape[0]}) "
                         "must have the same count")
    return _reprojection_errors(P, world, image)


def _reprojection_errors(P: np.ndarray, world: np.ndarray, image: np.ndarray) -> np.ndarray:
    """:func:`reprojection_errors` on validated float64 arrays."""
    # one matrix-vector product per row of P (thin (N x 3)(3 x 3) products are slow in numpy)
    x, y, z = (world @ P[k, :3] + P[k, 3] for k in range(3))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        np.divide(1.0, z, out=z)  # z now holds 1 / depth
        x *= z
        x -= image[:, 0]
        y *= z
        y -= image[:, 1]
        x *= x
        y *= y
        x += y
        err = np.sqrt(x, out=x)
    err[~np.isfinite(err) | ~np.isfinite(z)] = np.inf
    return err


# --------------------------------------------------------------------------------------------------
# K, R, T from P (start of the refinement) and the projection model with its Jacobian
# --------------------------------------------------------------------------------------------------

def krt_from_camera_matrix(P, points=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``P ~ K [R | T]`` with ``K[2, 2] = 1``, fx > 0 and a proper R, via the RQ decomposition of
    :func:`ptzcal.geometry.decompose.decompose` (``method="rq"``), the sign chosen so ``points`` (N, 3)
    or their centroid (3,) are in front. Without points the sign of P is taken as given (as
    :func:`normalize_camera_matrix` leaves it): the point ``C + P[2, :3]`` on the optical axis, whose depth
    is ``||P[2, :3]||^2 > 0``, is declared in front. Mirrored image axes come out as fy < 0 with a proper R.
    """
    P = as_matrix(P, (3, 4), "camera matrix")
    if points is None:
        try:
            C = -np.linalg.solve(P[:, :3], P[:, 3])
        except np.linalg.LinAlgError:
            raise DegenerateDataError("camera matrix has a singular left 3x3 block (centre at infinity)") from None
        points = C + P[2, :3]
    d = decompose(P, method="rq", points=points)
    return d.K, d.rotation, d.translation


def _skew_matrix(x: np.ndarray) -> np.ndarray:
    """[x]_x for x (..., 3) -> (..., 3, 3)."""
    z = np.zeros(x.shape[:-1])
    return np.stack([np.stack([z, -x[..., 2], x[..., 1]], -1),
                     np.stack([x[..., 2], z, -x[..., 0]], -1),
                     np.stack([-x[..., 1], x[..., 0], z], -1)], -2)


def _rotvec_g(v: np.ndarray, R: np.ndarray) -> np.ndarray:
    """G (3 x 3) of Gallego and Yezzi (2015), eq. (8): ``d(R(v) u)/dv = -R [u]_x G`` with
    ``G = (v v^T + (R^T - I)[v]_x) / |v|^2`` for R = R(v); at v = 0 it is I."""
    th2 = float(v @ v)
    if th2 < 1e-20:
        return np.eye(3)
    return (np.outer(v, v) + (R.T - np.eye(3)) @ _skew_matrix(v)) / th2


def _rotate_rows(points: np.ndarray, R: np.ndarray) -> np.ndarray:
    """``points @ R.T`` for (N, 3) points as three matrix-vector products (numpy runs the thin (N x 3)(3 x 3)
    product several times slower)."""
    out = np.empty_like(points)
    for k in range(3):  # three rows of R, not a loop over points
        np.matmul(points, R[k], out=out[:, k])
    return out


class _Model:
    """Pinhole projection with parameters [fx, fy, ox, oy, (skew), v (3), T (3)], ``R = R(v) R0``.

    The rotation is a left perturbation (about the camera axes) of a fixed start rotation R0, so v stays
    small and its standard error reads as radians about the camera's x, y, z axes.
    """

    def __init__(self, world: np.ndarray, image: np.ndarray, R0: np.ndarray, free_skew: bool):
        self.world, self.image, self.R0, self.free_skew = world, image, R0, free_skew
        self.u0 = _rotate_rows(world, R0)  # R0 X, (N, 3)
        self.names = ["fx", "fy", "ox", "oy"] + (["skew"] if free_skew else []) + \
            ["rot_x", "rot_y", "rot_z", "tx", "ty", "tz"]
        self.residual_count = 2 * world.shape[0]

    def split(self, p):
        k = 5 if self.free_skew else 4
        fx, fy, ox, oy = p[:4]
        s = p[4] if self.free_skew else 0.0
        return fx, fy, ox, oy, s, p[k:k + 3], p[k + 3:k + 6]

    def pack(self, K, v, T):
        intr = [K[0, 0], K[1, 1], K[0, 2], K[1, 2]] + ([K[0, 1]] if self.free_skew else [])
        return np.concatenate([intr, v, T])

    def camera(self, p):
        fx, fy, ox, oy, s, v, T = self.split(p)
        K = np.array([[fx, s, ox], [0.0, fy, oy], [0.0, 0.0, 1.0]])
        R = rotation_from_rotvec(v) @ self.R0
        return K, R, T

    def residuals(self, p):
        """All u residuals, then all v residuals (px), shape (2N,)."""
        return self._block(p, slice(None), jacobian=False)[0]

    def jacobian(self, p):
        """d residuals / d p (2N x p), rows in the order of :meth:`residuals`."""
        return self._block(p, slice(None))[1].T

    def blocks(self, p, jacobian: bool = True):
        """``(rows, r, J^T)`` for consecutive blocks of :data:`BLOCK` points (``r`` the block's u residuals,
        then its v residuals, (2k,); ``J^T`` (p, 2k)): what a sum over the points needs, with memory bounded
        by the block (the 2N x p Jacobian is never built)."""
        n = self.world.shape[0]
        for a in range(0, n, BLOCK):  # a loop over blocks, each fully vectorized
            rows = slice(a, min(a + BLOCK, n))
            yield (rows, *self._block(p, rows, jacobian))

    def normal_equations(self, p) -> tuple[np.ndarray, np.ndarray, float]:
        """``(J^T J, J^T r, r^T r)`` at ``p``, accumulated over blocks of points."""
        k = p.size
        JtJ, Jtr, ssr = np.zeros((k, k)), np.zeros(k), 0.0
        for _, r, Jt in self.blocks(p):
            JtJ += Jt @ Jt.T
            Jtr += Jt @ r
            ssr += float(r @ r)
        return JtJ, Jtr, ssr

    def _block(self, p, rows, jacobian: bool = True):
        """Residuals (u of the points ``rows``, then v) and, with ``jacobian``, the transposed Jacobian (p, 2k).

        ``X_c = R(v) u0 + T``; ``d X_c / dv = -[R(v) u0]_x M`` with ``M = R(v) G`` and G of Gallego and Yezzi
        (2015), eq. (8) (:func:`_rotvec_g`; ``R [a]_x = [R a]_x R``), so a pixel row ``a = d u / d X_c``
        gives ``d u / dv = ((R(v) u0) x a)^T M``: cross products, no (N, 3, 3) stacks.
        """
        fx, fy, ox, oy, s, v, T = self.split(p)
        Rv = rotation_from_rotvec(v)
        w = _rotate_rows(self.u0[rows], Rv)  # R(v) R0 X
        iz = 1.0 / (w[:, 2] + T[2])
        x, y = (w[:, 0] + T[0]) * iz, (w[:, 1] + T[1]) * iz
        n = x.size
        r = np.empty(2 * n)
        r[:n] = fx * x + s * y + ox - self.image[rows, 0]
        r[n:] = fy * y + oy - self.image[rows, 1]
        if not jacobian:
            return r, None
        k = 5 if self.free_skew else 4
        Jt = np.zeros((k + 6, 2 * n))  # rows: parameters; columns: the block's u residuals, then its v residuals
        Jt[0, :n], Jt[1, n:], Jt[2, :n], Jt[3, n:] = x, y, 1.0, 1.0
        if self.free_skew:
            Jt[4, :n] = y
        # d u / d X_c = iz [fx, s, -(fx x + s y)] and d v / d X_c = iz [0, fy, -fy y]; their cross products with w
        a2, b2 = -(fx * x + s * y), -fy * y
        w0, w1, w2 = w[:, 0], w[:, 1], w[:, 2]
        cu = np.stack([w1 * a2 - w2 * s, w2 * fx - w0 * a2, w0 * s - w1 * fx]) * iz  # (3, n)
        cv = np.stack([w1 * b2 - w2 * fy, -w0 * b2, w0 * fy]) * iz
        Mt = (Rv @ _rotvec_g(v, Rv)).T
        Jt[k:k + 3, :n] = Mt @ cu
        Jt[k:k + 3, n:] = Mt @ cv
        Jt[k + 3, :n] = fx * iz
        Jt[k + 4, :n] = s * iz
        Jt[k + 5, :n] = a2 * iz
        Jt[k + 4, n:] = fy * iz
        Jt[k + 5, n:] = b2 * iz
        return r, Jt


def projection_jacobian(K, R, T, world, free_skew: bool = False) -> tuple[np.ndarray, list[str]]:
    """Jacobian (2N x p) of the pixel coordinates (all u, then all v) with respect to
    [fx, fy, ox, oy, (skew), rot_x, rot_y, rot_z, tx, ty, tz] at the camera (K, R, T), rotations as
    small rotations about the camera axes. ``sigma^2 (J^T J)^-1`` is the Cramer-Rao bound for
    Gaussian pixel noise of standard deviation sigma. Returns (J, names)."""
    world = as_points(world, 3, "world points")
    K, R = as_matrix(K, (3, 3), "K"), as_matrix(R, (3, 3), "rotation")
    T = as_matrix(T, (3,), "translation")
    m = _Model(world, np.zeros((world.shape[0], 2)), R, free_skew)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        J = m.jacobian(m.pack(K, np.zeros(3), T))
    if not np.isfinite(J).all():
        raise InputError("some world points are on the camera's principal plane (zero depth): no Jacobian there")
    return J, m.names


# --------------------------------------------------------------------------------------------------
# RANSAC
# --------------------------------------------------------------------------------------------------

def camera_matrix_jacobian(K, R, T, free_skew: bool = False) -> np.ndarray:
    """d vec(P) / d params (12 x p) of ``P = K [R | T]`` (entries row-major) with respect to the parameters of
    :func:`projection_jacobian` ([fx, fy, ox, oy, (skew), rot_x, rot_y, rot_z, tx, ty, tz], rotations as small
    rotations about the camera axes, ``R -> R(v) R``). ``J cov J^T`` is the covariance of the entries of P.
    """
    RT = np.hstack([R, np.asarray(T, dtype=np.float64).reshape(3, 1)])
    cols = []
    for row, src in ((0, 0), (1, 1), (0, 2), (1, 2)) + (((0, 1),) if free_skew else ()):  # fx, fy, ox, oy, skew
        d = np.zeros((3, 4))
        d[row] = RT[src]
        cols.append(d)
    for k in range(3):  # d(R(v) R)/dv_k = [e_k]_x R; then the translation; six columns, not a loop over data
        d = np.zeros((3, 4))
        d[:, :3] = K @ _skew_matrix(np.eye(3)[k]) @ R
        cols.append(d)
    for k in range(3):
        d = np.zeros((3, 4))
        d[:, 3] = K[:, k]
        cols.append(d)
    return np.stack([c.reshape(12) for c in cols], axis=1)


def ransac_inliers(world, image, threshold_px: float, *, rng=None, confidence: float = 0.999,
                   max_samples: int = 20000, batch: int = 256) -> np.ndarray:
    """RANSAC over 6-point minimal samples; returns the boolean inlier mask (N,) of the best model,
    re-estimated once on its inliers by the normalized DLT.

    Each batch of minimal problems is solved at once: the 12 x 12 systems of all samples are stacked
    (on globally normalized points) and their null vectors found by one batched SVD; each sample's
    errors on all points come from one batched product. The number of samples adapts to the best inlier
    ratio w: ``log(1 - confidence) / log(1 - w^6)``.
    """
    threshold_px = as_positive(threshold_px, "RANSAC threshold", "pixels")
    world, image = check_correspondences(world, image)
    try:
        ok = not isinstance(confidence, (bool, str)) and np.ndim(confidence) == 0 and 0 < float(confidence) < 1
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InputError(f"RANSAC confidence must be in (0, 1), got {confidence!r}")
    max_samples = as_count(max_samples, "RANSAC max_samples")
    batch = as_count(batch, "RANSAC batch")
    if batch > 65536:
        raise InputError(f"RANSAC batch must be at most 65536 samples (memory), got {batch:g}")
    rng = as_rng(rng)
    n = world.shape[0]
    Tn = normalization_2d(image)
    U = normalization_3d(world)
    Xn = _normalized_columns(world, U).T
    xn = image * Tn[0, 0] + Tn[:2, 2]
    Xw = homogeneous(world)
    best_count, best_mask = -1, None
    needed, done = max_samples, 0
    while done < min(needed, max_samples):
        idx = np.argsort(rng.random((batch, n)), axis=1)[:, :MIN_POINTS] if n <= 64 else \
            _sample_indices(rng, batch, n)
        Xs, us, vs = Xn[idx], xn[idx, 0], xn[idx, 1]  # (S, 6, 4), (S, 6)
        A = np.zeros((batch, 12, 12))
        A[:, 0::2, 0:4] = Xs
        A[:, 1::2, 4:8] = Xs
        A[:, 0::2, 8:12] = -us[..., None] * Xs
        A[:, 1::2, 8:12] = -vs[..., None] * Xs
        _, _, Vt = np.linalg.svd(A)
        Pn = Vt[:, -1, :].reshape(batch, 3, 4)
        P = np.linalg.solve(Tn, Pn) @ U  # (S, 3, 4)
        proj = np.einsum("sij,nj->sni", P, Xw)  # (S, N, 3)
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = proj[..., :2] / proj[..., 2:]
            err2 = ((uv - image) ** 2).sum(-1)
        # an inlier must also be in front of the camera (consistently signed depth)
        depth_sign = np.sign(np.median(proj[..., 2], axis=1))[:, None]
        ok = (err2 <= min(threshold_px, 1e150) ** 2) & (proj[..., 2] * depth_sign > 0)
        counts = ok.sum(axis=1)
        k = int(np.argmax(counts))
        if counts[k] > best_count:
            best_count, best_mask = int(counts[k]), ok[k]
            w = best_count / n
            p_good = w ** MIN_POINTS  # probability that a sample is all inliers
            needed = 1 if w >= 1 else max_samples if p_good < 1e-12 else \
                int(min(np.ceil(np.log(1 - confidence) / np.log1p(-p_good)), max_samples))
        done += batch
    if best_count < MIN_POINTS + 1:
        raise EstimationError(f"RANSAC found no camera matrix with more than {best_count} inliers within "
                              f"{threshold_px} px: too many outliers, or the threshold is too small")
    # re-estimate on the inliers and take the consensus of that model (one local optimization step)
    try:
        P = dlt_normalized(world[best_mask], image[best_mask], check=False)
        mask = _reprojection_errors(P, world, image) <= threshold_px
        if mask.sum() >= best_count:
            best_mask = mask
    except DegenerateDataError:
        pass
    return best_mask


def _sample_indices(rng, batch: int, n: int) -> np.ndarray:
    """``batch`` samples of 6 distinct indices out of n (rejection of the rare repeats, vectorized)."""
    idx = rng.integers(0, n, size=(batch, MIN_POINTS))
    s = np.sort(idx, axis=1)
    bad = np.any(s[:, 1:] == s[:, :-1], axis=1)
    while bad.any():
        idx[bad] = rng.integers(0, n, size=(int(bad.sum()), MIN_POINTS))
        s = np.sort(idx, axis=1)
        bad = np.any(s[:, 1:] == s[:, :-1], axis=1)
    return idx


# --------------------------------------------------------------------------------------------------
# the estimator
# --------------------------------------------------------------------------------------------------

@dataclass
class CameraEstimate:
    """Result of :func:`estimate`.

    ``camera_matrix`` (3, 4) is scaled so ``||row3[:3]|| = 1`` with positive point depths; residuals
    in pixels for every input point (inliers and outliers); ``rms_px`` / ``max_px`` over the inliers.
    When refined: ``intrinsics``, ``rotation`` (world to camera), ``translation`` (world units),
    ``covariance`` (p x p over ``covariance_names``) and ``standard_errors`` (fx, fy, ox, oy[, skew] in px,
    rot_x/rot_y/rot_z_deg about the camera axes, tx, ty, tz in world units), and
    ``camera_matrix_covariance`` (12 x 12) of the entries of ``camera_matrix`` (row-major), first order
    (:func:`camera_matrix_jacobian`): what ``ptzcal decompose`` propagates into its standard errors.
    """

    camera_matrix: np.ndarray
    method: str
    refined: bool
    points: int
    inliers: np.ndarray
    residuals_px: np.ndarray
    rms_px: float
    max_px: float
    points_centroid: np.ndarray
    standard_errors: dict | None = None
    intrinsics: Intrinsics | None = None
    rotation: np.ndarray | None = None
    translation: np.ndarray | None = None
    covariance: np.ndarray | None = None
    covariance_names: list[str] | None = None
    camera_matrix_covariance: np.ndarray | None = None
    ransac_px: float | None = None
    free_skew: bool = False
    zero_skew_test: dict | None = None
    warnings: list[str] = field(default_factory=list)

    @property
    def inlier_indices(self) -> np.ndarray:
        return np.flatnonzero(self.inliers)

    @property
    def outlier_indices(self) -> np.ndarray:
        return np.flatnonzero(~self.inliers)

    def as_dict(self, world=None, image=None, residuals: bool = False) -> dict:
        """The CLI output mapping (see docs/estimate.md); ``world``/``image`` embed the points if given,
        ``residuals`` each point's reprojection error (``residuals_px``, input order)."""
        out = {
            "camera_matrix": self.camera_matrix,
            "method": self.method,
            "refined": self.refined,
            "points": self.points,
            "inliers": int(self.inliers.sum()),
        }
        if self.ransac_px is not None:
            out["ransac_px"] = self.ransac_px
            out["inlier_indices"] = self.inlier_indices
        out["rms_px"] = self.rms_px
        out["max_px"] = self.max_px
        out["points_centroid"] = self.points_centroid
        if self.refined:
            out["intrinsics"] = self.intrinsics.as_dict()
            out["standard_errors"] = self.standard_errors
            if self.camera_matrix_covariance is not None:
                out["camera_matrix_covariance"] = self.camera_matrix_covariance
        if self.zero_skew_test is not None:
            out["zero_skew_test"] = self.zero_skew_test
        out["worst_points"] = worst_points(self.residuals_px, self.inliers)
        if self.warnings:
            out["warnings"] = list(self.warnings)
        if residuals:
            out["residuals_px"] = self.residuals_px
        if world is not None and image is not None:
            out["world"] = np.asarray(world)
            out["image"] = np.asarray(image)
        return out


def estimate(world, image, method: str = "dlt", refine: bool = True, free_skew: bool = False,
             ransac_px: float | None = None, *, rng=None, max_iterations: int = 200,
             skew_test_level: float = SKEW_TEST_LEVEL) -> CameraEstimate:
    """Estimate the 3 x 4 camera matrix from N >= 6 non-coplanar correspondences.

    ``world`` (N, 3) world points, ``image`` (N, 2) pixels (u right, v down). ``method``: ``"dlt"``
    (normalized homogeneous DLT, the default) or ``"pinv"`` (a34 = 1; a PtzcalWarning is issued when
    the world origin is near the camera's principal plane, where it fails). ``refine``: Levenberg-
    Marquardt on the reprojection error (zero skew unless ``free_skew``), the maximum-likelihood
    estimate under Gaussian pixel noise, with standard errors. ``ransac_px``: RANSAC inlier threshold
    (px) over 6-point samples; the estimate is then computed on the inliers (``rng`` seeds it).

    The zero-skew refinement is tested against the free-skew one (:func:`zero_skew_test`, an F test at
    ``skew_test_level``): a PtzcalWarning says when the points contradict zero skew. A point whose residual
    stands out from the others (:func:`worst_points`) is named in a warning too.

    >>> from ptzcal.synth.rig import make_rig
    >>> rig = make_rig(7, n_points=60, noise_px=0.3)
    >>> est = estimate(rig.world, rig.image)
    >>> bool(abs(est.intrinsics.fx - rig.K[0, 0]) < 5 * est.standard_errors["fx"])
    True
    """
    _check_estimate_args(method, ransac_px, max_iterations, skew_test_level)
    world, image = check_correspondences(world, image)
    mask, W, I = _select_inliers(world, image, ransac_px, rng)
    notes: list[str] = []
    P = _linear_estimate(W, I, method, notes)
    result = dict(method=method, points=world.shape[0], inliers=mask,
                  ransac_px=None if ransac_px is None else float(ransac_px),
                  points_centroid=_mean_rows(W), free_skew=free_skew, warnings=notes)
    if not refine:
        return _finish(P, world, image, mask, refined=False, **result)
    fit = _refine(W, I, P, free_skew, max_iterations, method, notes)
    if not free_skew:
        test = result["zero_skew_test"] = _try_zero_skew_test(fit, max_iterations, skew_test_level, notes)
        if test is not None and not test["fits"]:
            _warn(notes, _skew_message(test))
    return _finish(fit.camera_matrix, world, image, mask, refined=True, fit=fit, **fit.result_fields(), **result)


def _check_estimate_args(method, ransac_px, max_iterations, skew_test_level) -> None:
    as_choice(method, METHODS, "method")
    if ransac_px is not None:
        as_positive(ransac_px, "ransac_px", "pixels")
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, (int, np.integer)) or max_iterations < 1:
        raise InputError(f"max_iterations must be a positive integer, got {max_iterations!r}")
    level = as_finite(skew_test_level, "skew_test_level")
    if level.ndim or not 0 < float(level) < 1:
        raise InputError(f"skew_test_level must be a number in (0, 1), got {skew_test_level!r}")


def _warn(notes: list[str], msg: str) -> None:
    notes.append(msg)
    warnings.warn(msg, PtzcalWarning, stacklevel=3)


def _select_inliers(world, image, ransac_px, rng):
    """(mask, inlier world, inlier image): all points, or RANSAC's inliers (which must still determine P)."""
    if ransac_px is None:
        return np.ones(world.shape[0], dtype=bool), world, image
    mask = ransac_inliers(world, image, float(ransac_px), rng=rng)
    W, I = check_correspondences(world[mask], image[mask])
    return mask, W, I


def _linear_estimate(W, I, method: str, notes: list[str]) -> np.ndarray:
    """The normalized DLT, or the pinv DLT with a warning when the world origin is near the principal plane."""
    P_dlt = dlt_normalized(W, I, check=False)
    if method != "pinv":
        return P_dlt
    P = dlt_pinv(W, I, check=False)
    depth = W @ P_dlt[2, :3] + P_dlt[2, 3]
    rel = abs(P_dlt[2, 3]) / np.sqrt(np.mean(depth ** 2))
    if rel < A34_WARN:
        _warn(notes, f"pinv fixes a34 = 1, but the world origin lies near the camera's principal plane "
                     f"(its depth is {rel:.2g} of the points' RMS depth, so the true a34 is near 0): the pinv "
                     "estimate is unreliable; use method='dlt' (ptzcal estimate --method dlt)")
    return P


@dataclass
class _Fit:
    """A refined camera in world coordinates centred on the points (``c``): the model, its optimum and
    covariance there, and the same camera and covariance in the given world coordinates."""

    model: _Model
    p: np.ndarray
    ssr: float
    centroid: np.ndarray
    K: np.ndarray
    R: np.ndarray
    T: np.ndarray
    covariance: np.ndarray
    standard_errors: dict

    @property
    def dof(self) -> int:
        return self.model.residual_count - self.p.size

    @property
    def camera_matrix(self) -> np.ndarray:
        return self.K @ np.hstack([self.R, self.T[:, None]])

    def standardized_squared_errors(self) -> np.ndarray:
        """Per point ``e_u^2 / (1 - h_u) + e_v^2 / (1 - h_v)`` (px^2), h the leverages of the fit."""
        JtJ, _, _ = self.model.normal_equations(self.p)
        M = np.linalg.pinv(JtJ)
        out = np.empty(self.model.world.shape[0])
        for rows, r, Jt in self.model.blocks(self.p):
            h = np.einsum("ij,ij->j", M @ Jt, Jt)
            e2 = r * r / np.clip(1.0 - h, 1e-12, None)
            k = e2.size // 2
            out[rows] = e2[:k] + e2[k:]
        return out

    def result_fields(self) -> dict:
        K = self.K
        # ||P[2, :3]|| = 1 already: _finish rescales by +-1 only, which leaves the covariance of P as it is
        JP = camera_matrix_jacobian(K, self.R, self.T, self.model.free_skew)
        return dict(standard_errors=self.standard_errors, rotation=self.R, translation=self.T,
                    intrinsics=Intrinsics(fx=K[0, 0], fy=K[1, 1], ox=K[0, 2], oy=K[1, 2], skew=K[0, 1]),
                    covariance=self.covariance, covariance_names=self.model.names,
                    camera_matrix_covariance=JP @ self.covariance @ JP.T)


def _refine(W, I, P, free_skew: bool, max_iterations: int, method: str, notes: list[str]) -> _Fit:
    """Levenberg-Marquardt from the linear estimate ``P`` (zero skew unless ``free_skew``), with covariance.

    It iterates in world coordinates centred on the points: with a world origin far away (UTM: 1e6 m) the
    translation and the rotation are otherwise nearly collinear and LM loses digits (0.03 px of fx at 5e6).
    """
    c = W.mean(axis=0)
    P_c = P.copy()
    P_c[:, 3] += P[:, :3] @ c
    K0, R0, T0 = krt_from_camera_matrix(P_c, np.zeros(3))
    model = _Model(W - c, I, R0, free_skew)
    if not free_skew:
        K0 = K0.copy()
        K0[0, 1] = 0.0
    sol = _solve(model, model.pack(K0, np.zeros(3), T0), max_iterations)
    p = sol.x
    if p[0] * K0[0, 0] <= 0 or p[1] * K0[1, 1] <= 0:
        raise EstimationError(f"the refinement drove a focal length through zero (fx {K0[0, 0]:.4g} -> {p[0]:.4g} px, "
                              f"fy {K0[1, 1]:.4g} -> {p[1]:.4g} px): the data do not fit a pinhole camera")
    if sol.status == 0:
        _warn(notes, f"the refinement stopped at its evaluation limit ({sol.nfev} evaluations) before converging: "
                     f"the {method} start may be poor" + ("; use method='dlt'" if method == "pinv" else ""))
    K, R, T_c = model.camera(p)
    return _fit_at(W - c, I, K, R, T_c, c, free_skew)


#: Levenberg-Marquardt stops when a step moves the scaled parameters by less than LM_XTOL of them, when the
#: relative decrease of the sum of squares (actual and predicted) is below LM_FTOL, or when the gradient's
#: cosine with every Jacobian column is below LM_GTOL: MINPACK's three tests, tighter than scipy's 1e-8 (at 12
#: noisy points scipy's default ended 2.5e-6 from the optimum in fx; these end within 1e-9)
LM_XTOL = 1e-12
LM_FTOL = 1e-15
LM_GTOL = 1e-12


@dataclass
class _Solution:
    """Levenberg-Marquardt's end: parameters, sum of squares (px^2), status (0: evaluation limit reached,
    1: converged) and the number of passes over the points."""

    x: np.ndarray
    ssr: float
    status: int
    nfev: int


def _solve(model: _Model, p0: np.ndarray, max_iterations: int) -> _Solution:
    """Levenberg-Marquardt on the model's reprojection errors; EstimationError when it fails.

    Each step solves ``(J^T J + mu D^2) d = -J^T r`` with the normal equations accumulated over blocks of points
    (:meth:`_Model.normal_equations`: memory is the block's, not 2N x p), D the running maximum of the column
    norms of J (MINPACK's scaling, scipy's ``x_scale="jac"``) and Nielsen's update of the damping mu
    (Madsen, Nielsen and Tingleff, *Methods for non-linear least squares problems*, 2004, 3.2).
    """
    if not np.all(np.isfinite(p0)):
        raise EstimationError("the linear estimate gives no finite camera to refine: the data do not fit a pinhole "
                              "camera")
    max_nfev = max_iterations * (len(p0) + 1)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # a trial step may put points at depth 0
        A, g, ssr = model.normal_equations(p0)
        if not (np.isfinite(ssr) and np.isfinite(A).all()):
            raise EstimationError("the refinement failed (the residuals are not finite at the linear estimate)")
        return _lm_steps(model, p0, A, g, ssr, max_nfev)


def _lm_steps(model: _Model, p: np.ndarray, A, g, ssr: float, max_nfev: int) -> _Solution:
    """The iterations of :func:`_solve` from ``p`` with its normal equations ``(A, g, ssr)``."""
    D = np.sqrt(np.diag(A))
    D[D == 0] = 1.0
    mu, nu, nfev = 1e-9, 2.0, 1
    while nfev < max_nfev:
        if ssr == 0 or np.max(np.abs(g) / D) <= LM_GTOL * np.sqrt(ssr):
            return _Solution(p, ssr, 1, nfev)
        try:
            step = np.linalg.solve(A + mu * np.diag(D * D), -g)
        except np.linalg.LinAlgError:
            step = np.full_like(p, np.nan)
        if not np.isfinite(step).all():
            raise EstimationError("the refinement failed (its normal equations are singular)")
        trial = p + step
        A_t, g_t, ssr_t = model.normal_equations(trial)
        nfev += 1
        predicted = float(mu * step @ (D * D * step) - g @ step)
        actual = ssr - ssr_t if np.isfinite(ssr_t) and np.isfinite(A_t).all() else -np.inf
        small_step = np.linalg.norm(D * step) <= LM_XTOL * (np.linalg.norm(D * p) + LM_XTOL)
        if actual > 0:
            rho = actual / predicted if predicted > 0 else 1.0
            small_change = actual <= LM_FTOL * ssr and predicted <= LM_FTOL * ssr
            p, A, g, ssr = trial, A_t, g_t, ssr_t
            D = np.maximum(D, np.sqrt(np.diag(A)))
            mu *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
            nu = 2.0
            if small_step or small_change:
                return _Solution(p, ssr, 1, nfev)
        else:
            if small_step:
                return _Solution(p, ssr, 1, nfev)
            mu *= nu
            nu *= 2.0
    return _Solution(p, ssr, 0, nfev)


def _fit_at(Wc, I, K, R, T_c, c, free_skew: bool) -> _Fit:
    """The covariance ``sigma^2 (J^T J)^-1``, ``sigma^2 = SSR / (2n - p)``, re-linearized at the optimum
    (v = 0, so the rotation errors are about the final camera axes) in the centred frame, and carried back
    to the given world coordinates: ``T = T_c - R c``, so dT/dT_c = I and dT/dv = [R c]_x."""
    m_opt = _Model(Wc, I, R, free_skew)
    p_opt = m_opt.pack(K, np.zeros(3), T_c)
    JtJ, _, ssr = m_opt.normal_equations(p_opt)
    dof = m_opt.residual_count - len(p_opt)
    sigma2 = ssr / dof if dof > 0 else float("nan")
    try:
        cov = sigma2 * np.linalg.inv(JtJ)
    except np.linalg.LinAlgError:
        raise EstimationError("the refined camera's Jacobian is singular: parameters not determined") from None
    if not (np.all(np.isfinite(cov)) and np.all(np.diag(cov) >= 0)):
        raise EstimationError("the refined camera's covariance is not finite and positive: the parameters are not "
                              "determined by the points")
    A = np.eye(len(p_opt))
    k = len(p_opt) - 6
    A[k + 3:, k:k + 3] = _skew_matrix(R @ c)
    cov = A @ cov @ A.T
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    std = {}
    for name, val in zip(m_opt.names, se, strict=True):
        if name.startswith("rot_"):
            std[name + "_deg"] = float(np.degrees(val))
        else:
            std[name] = float(val)
    std["sigma_px"] = float(np.sqrt(sigma2))
    return _Fit(m_opt, p_opt, ssr, c, K, R, T_c - R @ c, cov, std)


def zero_skew_test(fit: _Fit, max_iterations: int = 200, level: float = SKEW_TEST_LEVEL) -> dict:
    """Does zero skew fit? The F test of the zero-skew refinement against the free-skew one.

    Under i.i.d. Gaussian pixel noise (the model of the standard errors), with residual sums of squares
    SSR0 (zero skew, p parameters) and SSR1 (free skew, p + 1), ``F = (SSR0 - SSR1) / (SSR1 / (2n - p - 1))``
    follows F(1, 2n - p - 1) when the true skew is zero (exactly for a linear model, to first order here;
    Seber and Wild, *Nonlinear Regression*, 5.3). The free fit starts from the zero-skew optimum. Returns
    ``skew_px`` (the free fit's skew), ``rms_px`` and ``rms_free_skew_px`` (per point, Euclidean),
    ``f_statistic``, ``p_value``, ``level`` and ``fits`` (``p_value >= level``).
    """
    model = fit.model
    free = _Model(model.world, model.image, fit.R, True)
    K, _, T_c = model.camera(fit.p)
    sol = _solve(free, free.pack(K, np.zeros(3), T_c), max_iterations)
    ssr1 = min(sol.ssr, fit.ssr)  # LM from the nested optimum cannot end higher
    dof1 = free.residual_count - len(free.names)
    drop = fit.ssr - ssr1
    n = model.world.shape[0]
    if dof1 <= 0 or drop <= 1e-12 * fit.ssr or fit.ssr <= n * EXACT_FIT_PX ** 2:
        f_stat, p_value = 0.0, 1.0
    elif ssr1 <= 1e-300:
        f_stat, p_value = float("inf"), 0.0
    else:
        f_stat = drop / (ssr1 / dof1)
        p_value = float(special.fdtrc(1, dof1, f_stat))
    return {"skew_px": float(free.split(sol.x)[4]), "rms_px": float(np.sqrt(fit.ssr / n)),
            "rms_free_skew_px": float(np.sqrt(ssr1 / n)), "f_statistic": float(f_stat), "p_value": p_value,
            "level": float(level), "fits": bool(p_value >= level)}


def _try_zero_skew_test(fit: _Fit, max_iterations: int, level: float, notes: list[str]) -> dict | None:
    try:
        return zero_skew_test(fit, max_iterations, level)
    except EstimationError as exc:  # the zero-skew estimate stands; say that it was not checked
        _warn(notes, f"zero skew was not tested: the free-skew fit failed ({exc})")
        return None


def _skew_message(test: dict) -> str:
    return (f"zero skew does not fit these points: the free-skew fit has skew {test['skew_px']:.3g} px and lowers "
            f"the RMS from {test['rms_px']:.3f} to {test['rms_free_skew_px']:.3f} px (F test p = "
            f"{test['p_value']:.2g} < {test['level']:g} under Gaussian pixel noise); estimate with free_skew=True "
            "(ptzcal estimate --free-skew)")


def _finish(P, world, image, mask, **kw) -> CameraEstimate:
    everything = bool(mask.all())
    P = normalize_camera_matrix(P, world if everything else world[mask])
    res = _reprojection_errors(P, world, image)
    r_in = res if everything else res[mask]
    max_px = float(r_in.max())  # errors are >= 0 or inf (never NaN): finite max <=> all finite
    if not np.all(np.isfinite(P)) or not np.isfinite(max_px):
        raise EstimationError("the estimated camera puts some points on or behind its principal plane "
                              "(non-finite reprojection): the data do not fit a pinhole camera")
    with np.errstate(over="ignore"):
        rms = float(np.sqrt((r_in @ r_in) / r_in.size))  # sqrt(mean(r^2)) without an (N,) temporary
    if not np.isfinite(rms):
        raise EstimationError(f"the estimated camera misses the points by up to {max_px:.3g} px: the data "
                              "do not fit a pinhole camera")
    note = _stand_out_note(res, mask, kw.pop("fit", None))
    if note:
        _warn(kw["warnings"], note)
    return CameraEstimate(camera_matrix=P, refined=kw.pop("refined"), residuals_px=res,
                          rms_px=rms, max_px=max_px, **kw)


def worst_points(residuals_px, inliers=None, count: int = WORST_POINTS) -> list[dict]:
    """The ``count`` inliers with the largest reprojection errors, largest first, as
    ``{"index": row (0-based, input order), "residual_px": error}``: where to look for a mis-clicked point.

    >>> worst_points(np.array([0.1, 3.0, 0.2]), count=2)
    [{'index': 1, 'residual_px': 3.0}, {'index': 2, 'residual_px': 0.2}]
    """
    r = np.asarray(residuals_px, dtype=np.float64)
    rows = np.arange(r.size) if inliers is None else np.flatnonzero(inliers)
    k = min(count, rows.size)
    top = rows[np.argpartition(-r[rows], k - 1)[:k]] if k else rows[:0]
    top = top[np.argsort(-r[top], kind="stable")]
    return [{"index": int(i), "residual_px": float(r[i])} for i in top]


def _stand_out_note(res: np.ndarray, mask: np.ndarray, fit: _Fit | None = None) -> str | None:
    """A warning when the worst inlier is far outside the others' spread: the outlier test of the externally
    studentized residual (Cook and Weisberg, *Residuals and Influence in Regression*, 2.2), for 2D points.

    Each inlier's statistic is ``t_i = e_u^2 / (1 - h_u) + e_v^2 / (1 - h_v)`` with the leverages h (the
    diagonal of the hat matrix ``J (J^T J)^-1 J^T`` of a refined fit; 0 without refinement), so that the
    points the fit leans on are not under-rated. The noise variance without the point is ``s_i^2 = (SSR -
    t_i) / (d - 2)`` (d = 2n - parameters), and under Gaussian pixel noise ``t_i / (2 s_i^2)`` follows F(2,
    d - 2). The worst point is flagged when its p-value is below ``STAND_OUT_LEVEL / n`` (Bonferroni).
    """
    rows = np.flatnonzero(mask)
    n = rows.size
    params = 11 if fit is None else fit.p.size
    d = 2 * n - params
    if n < STAND_OUT_MIN_POINTS or d <= 4:
        return None
    r = res[rows]
    stat = r * r if fit is None else fit.standardized_squared_errors()
    ssr = float(r @ r)
    worst = int(np.argmax(stat))
    s2 = (ssr - float(stat[worst])) / (d - 2)
    if not s2 > 0:
        return None
    ratio = float(stat[worst]) / s2
    if res[rows[worst]] <= EXACT_FIT_PX or special.fdtrc(2, d - 2, ratio / 2) >= STAND_OUT_LEVEL / n:
        return None
    return (f"point {int(rows[worst])} (0-based row) is {res[rows[worst]]:.3g} px off, "
            f"{np.sqrt(ratio):.1f} times the other points' noise ({np.sqrt(s2):.2g} px per "
            "coordinate): a mis-clicked or mismatched point? Check it, remove it, or estimate robustly with "
            "ransac_px (ptzcal estimate --ransac PX); worst_points lists the largest errors")

