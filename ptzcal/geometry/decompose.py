"""Decompose a 3x4 camera matrix into intrinsics, rotation, translation, camera centre and orientation.

The model (docs/decompose.md; Trucco and Verri 6.3, OpenCV frame, ``X_cam = R X_world + T``)::

    M = gamma * K [R | T],   K = [[fx, skew, ox], [0, fy, oy], [0, 0, 1]]

so that, with zero skew and rows r1, r2, r3 of R,
``M / gamma = [[fx r1 + ox r3, fx Tx + ox Tz], [fy r2 + oy r3, fy Ty + oy Tz], [r3, Tz]]``.

``method="trucco"`` (default) follows Trucco & Verri (1998, section 6.3) / Strat (1984):

1. ``|gamma| = ||(m31, m32, m33)||``; divide M by it.
2. Sign ``sigma = +-1`` with ``r3 = sigma m3``, ``Tz = sigma m34``: chosen so the given points have
   positive depth (``sign_rule = "points"``), else so the world origin is in front of the camera, Tz > 0
   (``"origin"``); when neither decides (the origin on the principal plane, no points) so that the image
   axes are right-handed (``"right-handed"``, with a warning).
3. With q1, q2, q3 the first three entries of the rows: ``ox = q1.q3``, ``oy = q2.q3``,
   ``fx = sqrt(q1.q1 - ox^2)``, ``fy = sqrt(q2.q2 - oy^2)``, ``r1 = (q1 - ox q3) / fx``,
   ``r2 = (q2 - oy q3) / fy`` (skew is taken as zero: a skewed matrix shows up as ``orthogonality_error``).
4. R is replaced by its nearest rotation (the orthogonal polar factor, equal to SVD's ``U V^T``; here in
   closed form, because r1 and r2 are unit vectors orthogonal to r3); ``orthogonality_error`` is
   ``||R0 R0^T - I||_F`` of the unorthonormalized R0.
5. The camera centre C is the right null vector of M (its four signed 3x3 minors), exact whatever the
   skew; ``T = -R C`` with the orthonormalized R, so R, T and C agree.
6. ``det R0 = -1`` means the image axes are mirrored relative to the world (``handedness = "left"``):
   the returned rotation is the proper one (row r2 negated) and fy is negative to match.

``method="rq"``: RQ decomposition of ``M[:, :3]`` (Gram-Schmidt from the third row), which recovers the skew;
fx, fy > 0 before the same handedness rule.

A stack (N, 3, 4) is decomposed without a Python loop over the matrices: every step is an elementwise
operation on arrays of matrices (component-first layout), run on cache-sized blocks of 8192 to 16384 matrices
so the time per matrix does not grow with N (docs/performance.md).

World orientation (docs/conventions.md, "World orientation"): with the world up axis ``world_up``,
``tilt_deg`` is the elevation of the optical axis above the horizontal plane (positive looking up),
``pan_deg`` its azimuth, zero along the "forward" axis (+Y for up = +-Z, +Z for up = +-X or +-Y) and positive
turning right (clockwise seen from above, like a compass and like the head's pan), and ``roll_deg`` the
rotation about the optical axis (0 when the camera x axis is horizontal and its y axis points down;
positive turns the camera x axis towards its y axis).

Example
-------
>>> import numpy as np
>>> K = np.array([[1000.0, 0, 320], [0, 1000, 240], [0, 0, 1]])
>>> M = -3.0 * K @ np.hstack([np.eye(3), [[0.1], [0.2], [5.0]]])   # any non-zero scale
>>> d = decompose(M)
>>> round(d.fx, 9), round(d.oy, 9), d.sign_rule, d.handedness
(1000.0, 240.0, 'origin', 'right')
>>> np.round(d.camera_center, 12).tolist()
[-0.1, -0.2, -5.0]
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..errors import DegenerateDataError, InputError, PtzcalWarning
from .camera import Intrinsics
from .limits import MAX_WORLD_UNITS
from .rotations import rotvec_from_rotation
from .validate import as_choice, as_float_array, as_image_size, as_matrix, check_finite

METHODS = ("trucco", "rq")
FRAMES = ("opencv", "trucco")

# world up axis -> (up, forward) unit vectors; right = forward x up, so (right, forward, up) is right-handed
# and a positive pan turns the optical axis from forward towards right (clockwise seen from above).
_UP_FORWARD = {
    "z": ((0, 0, 1), (0, 1, 0)),
    "-z": ((0, 0, -1), (0, 1, 0)),
    "y": ((0, 1, 0), (0, 0, 1)),
    "-y": ((0, -1, 0), (0, 0, 1)),
    "x": ((1, 0, 0), (0, 0, 1)),
    "-x": ((-1, 0, 0), (0, 0, 1)),
}
WORLD_UP = tuple(_UP_FORWARD)
#: values of ``sign_rule`` and ``handedness``
SIGN_RULES = np.array(["points", "origin", "right-handed"])
HANDEDNESS = np.array(["right", "left"])

#: relative size below which a quantity counts as zero (rank, principal-plane and orthogonality tests)
_TINY = 1e-12
#: relative size below which M (its minors) or M[:, :3] (its determinant) counts as singular. For a finite camera
#: det(M[:, :3]) / (product of its row norms) is about 1 / sqrt((1 + (ox/fx)^2) (1 + (oy/fy)^2)), whatever the focal
#: length, so 1e-9 refuses no real camera, while a singular matrix written with 10 significant digits (relative
#: rounding 5e-11) is caught; _TINY would pass it on as a camera with a vanishing focal length.
_SINGULAR = 1e-9
#: orthogonality error above which the Trucco steps warn (about 0.6 degrees of non-orthogonality)
_ORTHO_WARN = 1e-2


def world_axes(world_up: str) -> np.ndarray:
    """Rows (right, forward, up) of the world horizontal frame for ``world_up`` (one of WORLD_UP, '+z' ok).

    ``forward`` is where pan is zero, ``right = forward x up`` where pan is +90 degrees.

    >>> world_axes("z").tolist()
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    """
    key = str(world_up).strip().lower().lstrip("+")
    if key not in _UP_FORWARD:
        raise InputError(f"world up axis must be one of {', '.join(WORLD_UP)}, got {world_up!r}")
    up, fwd = (np.asarray(v, dtype=np.float64) for v in _UP_FORWARD[key])
    return np.stack([np.cross(fwd, up), fwd, up])


@dataclass(frozen=True)
class Decomposition:
    """The parts of a camera matrix ``M ~ K [R | T]``; arrays of length N for a stack of N matrices.

    Lengths in world units, pixels for the intrinsics; ``pan``, ``tilt``, ``roll`` in radians with degree views
    ``pan_deg``, ``tilt_deg``, ``roll_deg``; ``covariance`` (17, 17) or (N, 17, 17) over :data:`COVARIANCE_NAMES`
    when the matrix came with one (``standard_errors`` its square roots). ``rotation`` (3, 3) or
    (N, 3, 3) is world-to-camera in the OpenCV frame (``frame="trucco"`` rotates the camera axes by 180
    degrees about the optical axis); ``camera_center`` is in world coordinates, ``translation = -R C``.
    """

    fx: float | np.ndarray
    fy: float | np.ndarray
    ox: float | np.ndarray
    oy: float | np.ndarray
    skew: float | np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    camera_center: np.ndarray
    pan: float | np.ndarray
    tilt: float | np.ndarray
    roll: float | np.ndarray
    orthogonality_error: float | np.ndarray
    handedness: str | np.ndarray
    sign_rule: str | np.ndarray
    method: str = "trucco"
    world_up: str = "z"
    frame: str = "opencv"
    image_width: int | None = None
    image_height: int | None = None
    warnings: tuple[str, ...] = field(default_factory=tuple)
    covariance: np.ndarray | None = None

    @property
    def pan_deg(self) -> float | np.ndarray:
        """Azimuth of the optical axis, degrees (``pan`` is radians)."""
        return _degrees(self.pan)

    @property
    def tilt_deg(self) -> float | np.ndarray:
        """Elevation of the optical axis above the world horizontal plane, degrees (positive looking up)."""
        return _degrees(self.tilt)

    @property
    def roll_deg(self) -> float | np.ndarray:
        """Rotation about the optical axis, degrees."""
        return _degrees(self.roll)

    @property
    def standard_errors(self) -> dict | None:
        """Standard errors of the parts (sqrt of ``covariance``'s diagonal), or None without a covariance:
        fx, fy, ox, oy, skew (px); pan_deg, tilt_deg, roll_deg, rot_x_deg, rot_y_deg, rot_z_deg (degrees;
        rot_* about the camera axes); camera_center, translation (world units, 3 each)."""
        if self.covariance is None:
            return None
        se = np.sqrt(np.clip(np.diagonal(self.covariance, axis1=-2, axis2=-1), 0.0, None))
        col = dict(zip(COVARIANCE_NAMES, np.moveaxis(se, -1, 0), strict=True))

        def val(a):
            return float(a) if np.ndim(a) == 0 else a

        out = {k: val(col[k]) for k in INTRINSIC_ERROR_NAMES}
        out.update({f"{k}_deg": val(np.degrees(col[k])) for k in ("pan", "tilt", "roll", "rot_x", "rot_y", "rot_z")})
        out["camera_center"] = np.stack([col["cx"], col["cy"], col["cz"]], axis=-1)
        out["translation"] = np.stack([col["tx"], col["ty"], col["tz"]], axis=-1)
        return out

    @property
    def is_stack(self) -> bool:
        return np.ndim(self.fx) == 1

    @cached_property
    def rotation_vector(self) -> np.ndarray:
        """Rodrigues vector(s) of ``rotation``, (3,) or (N, 3), radians (computed on first use)."""
        return rotvec_from_rotation(self.rotation, check=False)  # proper by construction

    @property
    def K(self) -> np.ndarray:
        """Intrinsic matrix/matrices (3, 3) or (N, 3, 3)."""
        fx, fy, ox, oy, s = (np.asarray(v, dtype=np.float64) for v in (self.fx, self.fy, self.ox, self.oy, self.skew))
        K = np.zeros(fx.shape + (3, 3))
        K[..., 0, 0], K[..., 0, 1], K[..., 0, 2] = fx, s, ox
        K[..., 1, 1], K[..., 1, 2], K[..., 2, 2] = fy, oy, 1.0
        return K

    @property
    def camera_matrix(self) -> np.ndarray:
        """``K [R | T]`` rebuilt from the parts, normalized so ``||row3[:3]|| = 1``."""
        RT = np.concatenate([self.rotation, self.translation[..., None]], axis=-1)
        if self.frame == "trucco":  # the Trucco-frame model u = -fx x/z + ox, v = -fy y/z + oy
            RT = np.diag([-1.0, -1.0, 1.0]) @ RT
        return self.K @ RT

    @property
    def intrinsics(self) -> Intrinsics | list[Intrinsics]:
        """:class:`Intrinsics` (a list of them for a stack), with the image size when given."""
        kw = {"image_width": self.image_width, "image_height": self.image_height}
        if not self.is_stack:
            return Intrinsics(fx=self.fx, fy=self.fy, ox=self.ox, oy=self.oy, skew=self.skew, **kw)
        return [Intrinsics(fx=a, fy=b, ox=c, oy=d, skew=e, **kw)
                for a, b, c, d, e in zip(self.fx, self.fy, self.ox, self.oy, self.skew, strict=True)]

    def as_dict(self) -> dict:
        """The mapping ``ptzcal decompose`` writes (numpy values; lists for a stack)."""
        out = {
            "intrinsics": {"fx": self.fx, "fy": self.fy, "ox": self.ox, "oy": self.oy, "skew": self.skew},
            "rotation": self.rotation,
            "translation": self.translation,
            "camera_center": self.camera_center,
            "rotation_vector": self.rotation_vector,
            "orientation": {"pan_deg": self.pan_deg, "tilt_deg": self.tilt_deg, "roll_deg": self.roll_deg,
                            "world_up": self.world_up},
            "orthogonality_error": self.orthogonality_error,
            "handedness": self.handedness,
            "sign_rule": self.sign_rule,
            "method": self.method,
        }
        if self.covariance is not None:  # the intrinsics' errors where a camera file keeps them (center/predict
            se = self.standard_errors       # propagate them); the pose's beside them
            out["standard_errors"] = {k: se[k] for k in INTRINSIC_ERROR_NAMES}
            out["pose_standard_errors"] = {k: v for k, v in se.items() if k not in INTRINSIC_ERROR_NAMES}
        if self.frame != "opencv":
            out["frame"] = self.frame
        if self.image_width is not None:
            out["image_width"] = self.image_width
            out["image_height"] = self.image_height
        return out


def _degrees(a):
    return float(np.degrees(a)) if np.ndim(a) == 0 else np.degrees(a)


# --- small helpers on component-first vectors of shape (3, N) -------------------------------------------------


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a, b):
    return np.stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _where_name(i: int, n: int, single: bool) -> str:
    return "camera matrix" if single else f"camera matrix {i} (of {n}, 0-based)"


def _fail(cls, bad: np.ndarray, reason: str, single: bool):
    i = int(np.flatnonzero(bad)[0])
    raise cls(f"{_where_name(i, bad.size, single)}: {reason}")


def _choose_sign(m, C, points):
    """sigma (n,), rule codes (n,) into SIGN_RULES, and the point counts for the warning (see the module
    docstring, step 2): (sigma, rule, split, minority, total) for one block (component-first ``m``, ``C``)."""
    n = m.shape[-1]
    a3, b3 = m[2, :3], m[2, 3]
    sigma = np.zeros(n)
    rule = np.full(n, 2, dtype=np.int8)  # SIGN_RULES[2] = "right-handed"
    minority = total = np.zeros(n, dtype=np.intp)
    if points is not None:
        # depth of X = r3.X + Tz = a3.(X - C) (before the sign); a point on the principal plane does not count
        if points.ndim == 2:
            depth = np.einsum("in,ki->kn", a3, points) + b3  # (K, n)
        else:
            depth = np.einsum("in,nki->kn", a3, points) + b3
        X = points[:, :, None] if points.ndim == 2 else np.moveaxis(points, 0, -1)  # (K, 3, n)
        dist = np.sqrt(((X - C[None]) ** 2).sum(axis=1))
        clear = np.abs(depth) > _TINY * dist
        npos = (clear & (depth > 0)).sum(axis=0)
        nneg = (clear & (depth < 0)).sum(axis=0)
        total = npos + nneg
        minority = np.minimum(npos, nneg)
        decided = total > 0
        sigma = np.where(decided, np.where(npos >= nneg, 1.0, -1.0), 0.0)
        rule[decided] = 0
    # the world origin: depth Tz = m34, its distance ||C||
    todo = sigma == 0
    origin_ok = todo & (np.abs(b3) > _TINY * np.sqrt(_dot(C, C)))
    sigma = np.where(origin_ok, np.sign(b3), sigma)
    rule[origin_ok] = 1
    # neither decides: make the image axes right-handed, det(M[:, :3]) > 0
    left = sigma == 0
    if left.any():
        det = _dot(m[0, :3], _cross(m[1, :3], m[2, :3]))
        sigma = np.where(left, np.sign(det), sigma)
    return sigma, rule, minority > 0, minority, total


#: matrices per block. Every step is an elementwise pass over (n,) arrays; on whole stacks of 10^6 matrices each
#: of the ~150 temporaries is 8 MB and streams through main memory (0.9 us per matrix against 0.25 us at 10^4),
#: while a block's temporaries (64 KB each) stay in the CPU caches (4096 to 16384 measured about the same).
_BLOCK = 8192

#: per-matrix failure codes of :func:`_decompose_block`, checked in this order after all blocks
_FAILURES = (
    (DegenerateDataError, "the third row's first three entries are zero (m31 = m32 = m33 = 0): "
                          "not a finite projective camera"),
    (DegenerateDataError, "the matrix has rank < 3, so it is not a camera matrix"),
    (DegenerateDataError, "M[:, :3] is singular: the camera centre is at infinity (an affine camera), "
                          "which this decomposition does not handle"),
    (DegenerateDataError, "a focal length comes out zero or non-finite (one of the first two rows is negligible "
                          "against the others): not a finite projective camera"),
    (DegenerateDataError, "the matrix is too close to rank 2 for a stable rotation (its rows are nearly "
                          "dependent): not a usable camera matrix"),
)


def _decompose_block(S, points, trucco: bool, trucco_frame: bool, axes, out: dict, lo: int) -> None:
    """Decompose the block ``S`` (n, 3, 4) into ``out[key][lo:lo + n]`` (steps 1-6 of the module docstring).

    Never raises: a matrix that fails a check gets ``out["fail"] = 1, 2, 3 or 4`` (the rows of ``_FAILURES``) and
    garbage elsewhere; :func:`decompose` raises for the first one after all blocks.
    """
    n = S.shape[0]
    sl = slice(lo, lo + n)
    fail = out["fail"][sl]
    # component-first layout: m[i, j] is the (n,) array of entry (i, j)
    m = np.ascontiguousarray(S.transpose(1, 2, 0))
    sq = m * m
    sq3 = sq[:, :3].sum(axis=1)  # (3, n) squared norms of the rows of M[:, :3]
    g2 = sq3[2]
    gamma = np.sqrt(g2)
    # the checks are relative to the columns they involve: world coordinates far from their origin (e.g. UTM,
    # a large fourth column) or in small units are still a camera
    fail[gamma <= _TINY * np.sqrt(sq3.sum(axis=0))] = 1
    m /= gamma
    col = np.sqrt(sq.sum(axis=0))  # (4, n) column norms of M
    col /= gamma

    # right null vector of M: its signed 3x3 minors h_j = (-1)^j det(M without column j)
    c0, c1, c2, c3 = m[:, 0], m[:, 1], m[:, 2], m[:, 3]
    x23 = _cross(c2, c3)
    h = np.stack([_dot(c1, x23), -_dot(c0, x23), _dot(c0, _cross(c1, c3)), -_dot(c0, _cross(c1, c2))])
    # rank < 3: every minor negligible against the product of its three columns' norms (its Hadamard bound)
    c01, c23 = col[0] * col[1], col[2] * col[3]
    bound = np.stack([col[1] * c23, col[0] * c23, c01 * col[3], c01 * col[2]])
    fail[(fail == 0) & (np.abs(h) <= _SINGULAR * bound).all(axis=0)] = 2
    a_norm = np.sqrt((sq3[0] / g2) * (sq3[1] / g2))  # product of the row norms of M[:, :3] / gamma (row 3: 1)
    fail[(fail == 0) & (np.abs(h[3]) <= _SINGULAR * a_norm)] = 3
    C = h[:3] / h[3]

    sigma, rule, split, minority, total = _choose_sign(m, C, None if points is None else
                                                       points if points.ndim == 2 else points[sl])
    m[:, :3] *= sigma
    q1, q2, q3 = m[0, :3], m[1, :3], m[2, :3]

    ox = _dot(q1, q3)
    oy = _dot(q2, q3)
    if trucco:
        fx = np.sqrt(np.maximum(_dot(q1, q1) - ox * ox, 0.0))
        fy = np.sqrt(np.maximum(_dot(q2, q2) - oy * oy, 0.0))
        r1 = (q1 - ox * q3) / fx
        r2 = (q2 - oy * q3) / fy
        skew = 0.0
    else:  # RQ by Gram-Schmidt from the bottom row: q2 = fy r2 + oy r3, q1 = fx r1 + skew r2 + ox r3
        w2 = q2 - oy * q3
        fy = np.sqrt(_dot(w2, w2))
        r2 = w2 / fy
        skew = _dot(q1, r2)
        w1 = q1 - skew * r2 - ox * q3
        fx = np.sqrt(_dot(w1, w1))
        r1 = w1 / fx
    r3 = q3

    # R0 R0^T - I from the six dot products
    d11, d22, d33 = _dot(r1, r1) - 1, _dot(r2, r2) - 1, _dot(r3, r3) - 1
    d12, d13, d23 = _dot(r1, r2), _dot(r1, r3), _dot(r2, r3)
    ortho = np.sqrt(d11 ** 2 + d22 ** 2 + d33 ** 2 + 2 * (d12 ** 2 + d13 ** 2 + d23 ** 2))

    # det R0 = det(sigma M[:, :3]) / (fx fy) (R0's rows are row operations on those of sigma M[:, :3], fx, fy > 0)
    # and det M[:, :3] = -h[3], so the sign of det R0 is that of -sigma h[3]
    left = sigma * h[3] > 0
    flip = np.where(left, -1.0, 1.0)
    r2 = r2 * flip

    if trucco:
        # nearest rotation (orthogonal polar factor (R0 R0^T)^(-1/2) R0) in closed form: r3 is a unit vector
        # orthogonal to the unit vectors r1, r2, so only the 2x2 block [[1, c], [c, 1]] of R0 R0^T differs
        # from I; its inverse square root is [[alpha, beta], [beta, alpha]]
        c = d12 * flip  # r1.r2 after the flip
        ip, im = 1.0 / np.sqrt(1.0 + c), 1.0 / np.sqrt(1.0 - c)
        alpha, beta = 0.5 * (ip + im), 0.5 * (ip - im)
        r1, r2 = alpha * r1 + beta * r2, beta * r1 + alpha * r2
    # (rq: Gram-Schmidt rows are orthonormal to rounding already)
    # nearly dependent rows make the closed forms lose every digit: refuse what is not a rotation to 1e-9
    worst = np.maximum.reduce([np.abs(_dot(r1, r1) - 1), np.abs(_dot(r2, r2) - 1), np.abs(_dot(r1, r2)),
                               np.abs(_dot(r1, r3)), np.abs(_dot(r2, r3))])
    fail[(fail == 0) & ~(worst <= 1e-9)] = 5

    finite = np.isfinite(r1).all(axis=0) & np.isfinite(r2).all(axis=0) & np.isfinite(C).all(axis=0)
    fail[(fail == 0) & ~((fx > 0) & (fy > 0) & np.isfinite(fx) & np.isfinite(fy) & finite)] = 4
    out["fx"][sl], out["fy"][sl], out["ox"][sl], out["oy"][sl] = fx, fy * flip, ox, oy
    out["skew"][sl] = skew * flip
    out["ortho"][sl], out["left"][sl], out["rule"][sl] = ortho, left, rule
    out["split"][sl], out["minority"][sl], out["total"][sl] = split, minority, total
    out["pan"][sl], out["tilt"][sl], out["roll"][sl] = _orientation(r1, r2, r3, axes)
    rot, T = out["rotation"][sl], out["translation"][sl]
    s = -1.0 if trucco_frame else 1.0  # the Trucco frame negates the camera x and y axes
    for i, (r, si) in enumerate(((r1, s), (r2, s), (r3, 1.0))):  # three rows, not a loop over matrices
        rot[:, i] = r.T if si == 1.0 else -r.T
        T[:, i] = -si * _dot(r, C)
        out["camera_center"][sl, i] = C[i]  # column by column: 3x faster than writing C.T


def decompose(M, method: str = "trucco", world_up: str = "z", points=None, image_size=None,
              frame: str = "opencv", covariance=None) -> Decomposition:
    """Decompose camera matrix ``M`` (3, 4), or a stack (N, 3, 4), into K, R, T, C and orientation.

    Parameters
    ----------
    M : array (3, 4) or (N, 3, 4)
        Camera matrix/matrices ``~ K [R | T]``, any non-zero scale and sign.
    method : "trucco" (zero skew, docs/decompose.md) or "rq" (RQ of M[:, :3], recovers skew).
    world_up : "z" (default), "-z", "y", "-y", "x" or "-x": the world axis pointing up, for pan/tilt/roll.
    points : array (K, 3) or (3,) (shared by a stack) or (N, K, 3), optional
        World points known to be in front of the camera (the calibration points, or their centroid): they
        choose the sign of M. Without them the world origin is assumed to be in front.
    image_size : (width, height) in pixels, optional; recorded for later commands.
    frame : "opencv" (default: x right, y down) or "trucco" (x, y negated; the model
        ``u = -fx x/z + ox``). The intrinsics, centre and orientation do not depend on it.
    covariance : array (12, 12) or (N, 12, 12), optional
        Covariance of the entries of M (row-major, at M's scale), e.g. ``camera_matrix_covariance`` of
        :func:`ptzcal.geometry.dlt.estimate`. Propagated to first order into ``covariance`` /
        ``standard_errors`` of the parts (:func:`propagate_covariance`).

    Returns
    -------
    Decomposition
        Floats for one matrix, arrays of length N for a stack.

    Raises
    ------
    InputError
        Wrong shape, non-finite entries, bad method/world_up/points/image_size, a covariance that is not
        symmetric positive semi-definite.
    DegenerateDataError
        The third row's first three entries are zero, M has rank < 3, or M[:, :3] is singular (a camera
        centre at infinity).
    """
    as_choice(method, METHODS, "decomposition method")
    as_choice(frame, FRAMES, "camera frame")
    axes = world_axes(world_up)
    up_name = str(world_up).strip().lower().lstrip("+")
    M = as_matrix(M, (3, 4), "camera matrix", allow_stack=True)
    single = M.ndim == 2
    stack = M[None] if single else M
    n = stack.shape[0]
    if n == 0:
        raise InputError("camera matrix stack is empty, got shape (0, 3, 4)")
    size = (None, None) if image_size is None else as_image_size(image_size)
    points = _check_points(points, n)
    cov = None if covariance is None else as_covariance(covariance, n, single)
    out = _decompose_stack(stack, points, method, frame, axes, single)
    notes = _warn_about(out, method, n, single)
    cov_parts = None
    if cov is not None:
        cov_parts = _propagate(stack, cov, out, points, method, frame, axes)
    return _result(out, single, cov_parts, method=method, world_up=up_name, frame=frame, image_width=size[0],
                   image_height=size[1], warnings=tuple(notes))


def _check_points(points, n: int):
    """The points that choose the sign: (K, 3) shared or (N, K, 3) per matrix, finite, within MAX_WORLD_UNITS;
    or None."""
    if points is None:
        return None
    points = as_float_array(points, "points")
    if points.shape == (3,):  # one point
        points = points[None]
    ok = (points.ndim == 2 and points.shape[1] == 3 and points.shape[0] >= 1) or \
         (points.ndim == 3 and points.shape[0] == n and points.shape[2] == 3 and points.shape[1] >= 1)
    if not ok:
        raise InputError(f"points must have shape (K, 3) or (N, K, 3) with N = {n} matrices, "
                         f"got {tuple(points.shape)}")
    check_finite(points.reshape(-1, 3), "points")
    if points.size and np.abs(points).max() > MAX_WORLD_UNITS:
        raise InputError(f"points must be within {MAX_WORLD_UNITS:g} world units, got {np.abs(points).max():g}: "
                         "give them in a larger unit")
    return points


def _decompose_stack(stack, points, method: str, frame: str, axes, single: bool) -> dict:
    """Steps 1-6 on a validated stack (n, 3, 4): the per-matrix arrays of :func:`_decompose_block`; raises the
    first matrix's failure (``_FAILURES``) after all blocks."""
    n = stack.shape[0]
    # the decomposition is scale invariant: bring each matrix's largest entry into [0.5, 1) by a power of two
    # (exact), so that squares of entries neither overflow (1e300) nor underflow (1e-300)
    big = np.abs(stack).max(axis=(1, 2))
    if np.any(big == 0):
        _fail(DegenerateDataError, big == 0, "all entries are zero: not a camera matrix", single)
    exponent = np.frexp(big)[1]
    if np.any(exponent != 0):
        stack = np.ldexp(stack, -exponent[:, None, None])
    out = {k: np.empty(n) for k in ("fx", "fy", "ox", "oy", "skew", "ortho", "pan", "tilt", "roll")}
    out.update(rotation=np.empty((n, 3, 3)), translation=np.empty((n, 3)), camera_center=np.empty((n, 3)),
               left=np.empty(n, dtype=bool), rule=np.empty(n, dtype=np.int8), fail=np.zeros(n, dtype=np.int8),
               split=np.empty(n, dtype=bool), minority=np.empty(n, dtype=np.intp), total=np.empty(n, dtype=np.intp))
    sel = _axis_selection(axes)
    # only matrices that fail a check divide by zero (or overflow): they are refused after all blocks
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # n // _BLOCK equal blocks of _BLOCK to 2 _BLOCK matrices (no small remainder block: each costs ~250 calls)
        edges = np.linspace(0, n, max(1, n // _BLOCK) + 1).astype(np.intp)
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):  # cache-sized blocks, not a loop over matrices
            _decompose_block(stack[lo:hi], points, method == "trucco", frame == "trucco", sel, out, int(lo))
    for code, (cls, reason) in enumerate(_FAILURES, start=1):
        bad = out["fail"] == code
        if bad.any():
            _fail(cls, bad, reason, single)
    return out


def _warn_about(out: dict, method: str, n: int, single: bool) -> list[str]:
    """The PtzcalWarnings of a decomposition (points on both sides, the sign from handedness, a skewed or noisy
    rotation); returns the notes the result keeps (the orthogonality one)."""
    if out["split"].any():
        i = int(np.flatnonzero(out["split"])[0])
        warnings.warn(f"{_where_name(i, n, single)}: {int(out['minority'][i])} of {int(out['total'][i])} "
                      "points are behind the camera whichever sign is chosen; kept the majority in front",
                      PtzcalWarning, stacklevel=3)
    plane = out["rule"] == 2
    if plane.any():
        i = int(np.flatnonzero(plane)[0])
        warnings.warn(f"{_where_name(i, n, single)}: the world origin lies on the camera's principal plane and no "
                      "points were given, so the sign of the matrix was chosen to make the image axes right-handed "
                      "(sign_rule: right-handed); pass the calibration points to be sure", PtzcalWarning, stacklevel=3)
    ortho = out["ortho"]
    notes = []
    if method == "trucco":
        big = ortho > _ORTHO_WARN
        if big.any():
            i = int(np.flatnonzero(big)[0])
            msg = (f"{_where_name(i, n, single)}: the Trucco steps give a rotation {ortho[i]:.3g} from orthonormal "
                   f"({int(big.sum())} of {n} matrices above {_ORTHO_WARN}): the matrix has skew or noise; the nearest "
                   "rotation is returned and skew is reported as 0 (use method 'rq' to estimate the skew)")
            notes.append(msg)
            warnings.warn(msg, PtzcalWarning, stacklevel=3)
    return notes


def _result(out: dict, single: bool, cov_parts, **kw) -> Decomposition:
    """The :class:`Decomposition` of the per-matrix arrays (floats and single matrices for one matrix)."""
    hand = HANDEDNESS[out["left"].view(np.uint8)]
    rule = SIGN_RULES[out["rule"]]
    scalars = {k: out[k] for k in ("fx", "fy", "ox", "oy", "skew", "pan", "tilt", "roll")}
    arrays = {"rotation": out["rotation"], "translation": out["translation"], "camera_center": out["camera_center"]}
    if single:
        return Decomposition(**{k: float(v[0]) for k, v in scalars.items()}, **{k: v[0] for k, v in arrays.items()},
                             orthogonality_error=float(out["ortho"][0]), handedness=str(hand[0]),
                             sign_rule=str(rule[0]), covariance=None if cov_parts is None else cov_parts[0], **kw)
    return Decomposition(**scalars, **arrays, orthogonality_error=out["ortho"], handedness=hand, sign_rule=rule,
                         covariance=cov_parts, **kw)


# --- first-order propagation of the covariance of M -----------------------------------------------------------

#: the parts :func:`propagate_covariance` propagates into, in the order of ``Decomposition.covariance``: pixels,
#: radians (the orientation; ``rot_*`` small rotations about the camera axes, ``R -> R(rot) R``), world units
COVARIANCE_NAMES = ("fx", "fy", "ox", "oy", "skew", "pan", "tilt", "roll", "rot_x", "rot_y", "rot_z",
                    "cx", "cy", "cz", "tx", "ty", "tz")
#: the standard errors a camera file keeps under ``standard_errors`` (px); decompose writes the pose's as
#: ``pose_standard_errors``
INTRINSIC_ERROR_NAMES = ("fx", "fy", "ox", "oy", "skew")
#: central-difference step along each principal direction of the covariance, in its standard deviations
_STEP_SIGMA = 1e-3
#: ... but at least this fraction of ||M|| (directions with a negligible variance still get a clean derivative)
_STEP_MIN = 1e-8
#: a covariance whose most negative eigenvalue exceeds this fraction of its largest is not positive semi-definite
_PSD_TOL = 1e-9


def as_covariance(covariance, n: int, single: bool) -> np.ndarray:
    """A (n, 12, 12) stack of symmetric positive semi-definite covariances of camera-matrix entries, else InputError.

    Symmetric to 1e-9 of the largest entry, eigenvalues above ``-_PSD_TOL`` times the largest."""
    cov = as_float_array(covariance, "camera matrix covariance")
    want = (12, 12) if single else (n, 12, 12)
    if cov.shape == (12, 12) and not single:
        cov = np.broadcast_to(cov, want)
    if cov.shape != want:
        raise InputError(f"camera matrix covariance must have shape {want} (the 12 entries of the matrix, row-major), "
                         f"got {tuple(cov.shape)}")
    check_finite(cov.reshape(-1, 12), "camera matrix covariance")
    cov = cov.reshape(-1, 12, 12)
    scale = np.abs(cov).max(axis=(1, 2))
    asym = np.abs(cov - np.swapaxes(cov, -1, -2)).max(axis=(1, 2))
    bad = asym > 1e-9 * scale
    if bad.any():
        _fail(InputError, bad, f"its covariance is not symmetric (|C - C^T| up to {asym[bad][0]:.3g})", single)
    low = np.linalg.eigvalsh(0.5 * (cov + np.swapaxes(cov, -1, -2)))
    bad = low[:, 0] < -_PSD_TOL * np.maximum(low[:, -1], 0.0)
    if bad.any() or not np.all(low[:, -1] >= 0):
        bad = bad | ~(low[:, -1] >= 0)
        _fail(InputError, bad, f"its covariance is not positive semi-definite (eigenvalue {low[bad][0, 0]:.3g})",
              single)
    return cov


def propagate_covariance(M, covariance, **kwargs) -> np.ndarray:
    """First-order covariance (..., 17, 17) of the parts :data:`COVARIANCE_NAMES` of ``decompose(M, **kwargs)``
    from the covariance (12, 12) (or (N, 12, 12)) of the entries of M: ``J C J^T``, J by central differences.

    The differences run along the principal directions of C (``C = sum_k s_k u_k u_k^T``): a step of
    ``1e-3 sqrt(s_k)`` (at least ``1e-8 ||M||``) each way along ``u_k``, all 24 perturbed matrices of each M
    decomposed as one stack, so ``J C J^T = sum_k g_k g_k^T`` with ``g_k = sqrt(s_k) dparts/du_k``.
    Differences of angles are wrapped; the rotation's are ``rotvec(R(+) R(-)^T)``. Checked against Monte Carlo
    in tests/geometry/test_decompose_covariance.py. Same as ``decompose(M, covariance=C, ...).covariance``.

    >>> import numpy as np
    >>> K = np.array([[1000.0, 0, 320], [0, 1000, 240], [0, 0, 1]])
    >>> M = K @ np.hstack([np.eye(3), [[0.1], [0.2], [5.0]]])
    >>> C = np.zeros((12, 12)); C[2, 2] = 4.0                 # sd 2 on m13 (= fx r13 + ox r33) alone
    >>> float(np.round(np.sqrt(propagate_covariance(M, C)[2, 2]), 9))   # sd of ox: 2 px
    2.0
    """
    return decompose(M, covariance=covariance, **kwargs).covariance


def _parts(out: dict) -> np.ndarray:
    """(n, 14) of the scalar parts (fx .. roll, camera centre, translation) and the rotations (n, 3, 3)."""
    cols = [out[k] for k in ("fx", "fy", "ox", "oy", "skew", "pan", "tilt", "roll")]
    return np.column_stack(cols + [out["camera_center"], out["translation"]])


def _propagate(stack, cov, out, points, method: str, frame: str, axes) -> np.ndarray:
    """J C J^T (n, 17, 17) in the order of :data:`COVARIANCE_NAMES` (see :func:`propagate_covariance`)."""
    n = stack.shape[0]
    s, U = np.linalg.eigh(cov)  # (n, 12), (n, 12, 12): columns u_k
    s = np.clip(s, 0.0, None)
    norm = np.sqrt((stack.reshape(n, 12) ** 2).sum(axis=1))
    step = np.maximum(_STEP_SIGMA * np.sqrt(s), _STEP_MIN * norm[:, None])  # (n, 12)
    delta = np.swapaxes(U, 1, 2) * step[:, :, None]  # (n, 12 directions, 12 entries)
    base = stack.reshape(n, 1, 12)
    pert = np.concatenate([base + delta, base - delta], axis=1).reshape(n * 24, 3, 4)
    pts = points if points is None or points.ndim == 2 else np.repeat(points, 24, axis=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PtzcalWarning)  # the warnings belong to M, said once already
        po = _decompose_stack(pert, pts, method, frame, axes, False)
    vals = _parts(po).reshape(n, 2, 12, -1)
    d = vals[:, 0] - vals[:, 1]  # (n, 12, 14)
    d[..., 5:8] = (d[..., 5:8] + np.pi) % (2 * np.pi) - np.pi  # pan, tilt, roll: wrapped differences
    rot = po["rotation"].reshape(n, 2, 12, 3, 3)
    d_rot = rotvec_from_rotation(rot[:, 0] @ np.swapaxes(rot[:, 1], -1, -2), check=False)  # (n, 12, 3)
    g = np.concatenate([d[..., :8], d_rot, d[..., 8:]], axis=-1)  # (n, 12, 17) in COVARIANCE_NAMES order
    g *= (np.sqrt(s) / (2.0 * step))[:, :, None]
    return np.einsum("nki,nkj->nij", g, g)


def _axis_selection(axes):
    """``world_axes`` rows are signed unit vectors along the world axes: ((index, sign), ...) per row, or the
    matrix itself when it is not such a signed permutation (then :func:`_in_axes` multiplies)."""
    j = np.abs(axes).argmax(axis=1)
    sgn = axes[np.arange(3), j]
    if np.array_equal(np.abs(sgn), np.ones(3)):
        return tuple((int(k), float(v)) for k, v in zip(j, sgn, strict=True))
    return axes


def _in_axes(sel, r):
    """``axes @ r`` for component-first vectors r (3, n) as three (n,) arrays, ``sel = _axis_selection(axes)``:
    a signed selection of the rows of r (no arithmetic) for the world axes."""
    if isinstance(sel, np.ndarray):
        return list(sel @ r)
    return [r[k] if v > 0 else -r[k] for k, v in sel]


def _orientation(r1, r2, r3, axes):
    """pan, tilt, roll (radians, (N,)) of a camera with world-to-camera rows r1, r2, r3 (component-first).

    In the world horizontal frame (right, forward, up) = ``axes``: the optical axis is d = r3,
    ``pan = atan2(d.right, d.forward)`` in (-180, 180], ``tilt = atan2(d.up, hypot(d.right, d.forward))``.
    The level camera x axis is ``x0 = d x up``, with ``y0 = d x x0`` pointing down;
    ``roll = atan2(r1.y0, r1.x0)``. Looking straight up or down, pan is read from the camera's y axis (which
    points along the heading looking up, against it looking down) and roll is 0.
    """
    d0, d1, d2 = _in_axes(axes, r3)
    x0, x1, x2 = _in_axes(axes, r1)  # axes: from _axis_selection
    h2 = d0 * d0 + d1 * d1
    horiz = np.sqrt(h2)  # unit vectors: no overflow, and 10x faster than np.hypot
    tilt = np.arctan2(d2, horiz)
    # "+ 0.0" turns -0.0 into +0.0, so atan2 stays in (-pi, pi] (it returns -pi only for y = -0.0)
    pan = np.arctan2(d0 + 0.0, d1)
    # level x axis d x e_up = (d1, -d0, 0) and y axis d x (d1, -d0, 0) = (d0 d2, d1 d2, -h2), multiplied out
    roll = np.arctan2(d2 * (x0 * d0 + x1 * d1) - x2 * h2 + 0.0, x0 * d1 - x1 * d0)
    pole = horiz <= _TINY
    if pole.any():  # rare: only the cameras looking straight up or down
        y0, y1, _ = (c[pole] for c in _in_axes(axes, r2))
        s = np.where(d2[pole] >= 0, 1.0, -1.0)
        pan[pole] = np.arctan2(s * y0 + 0.0, s * y1)
        roll[pole] = 0.0
    return pan, tilt, roll
