"""Rotations and the pan-tilt head, in the conventions of ``docs/conventions.md``.

Camera frame: x right, y down, z forward (OpenCV). Pan ψ turns about the camera's vertical axis (y):
positive pan turns the optical axis towards +x (right). Tilt τ turns about the camera's horizontal
axis (x): positive tilt turns the optical axis up (towards -y).

The head pans about its fixed vertical axis, then tilts about the panned horizontal axis, so the
camera-to-base rotation is ``B(ψ, τ) = Ry(ψ) Rx(τ)`` (:func:`base_from_camera`). With the OpenCV frame,
``Rx(τ) [0, 0, 1] = [0, -sin τ, cos τ]``: positive tilt looks up, as it should.

All functions take radians and accept scalars or arrays (broadcast), returning (..., 3, 3).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .validate import as_finite, as_float_array

#: rotation angles beyond this many radians (in magnitude) are refused: cos and sin lose every digit there,
#: and squares of rotation-vector components overflow
MAX_ANGLE = 1e15


class AngleDegrees:
    """Degree views ``pan_deg``, ``tilt_deg``, ``roll_deg`` of a result's ``pan``, ``tilt``, ``roll`` (radians,
    scalars): the one home of these three properties for the rotation-fit results."""

    @property
    def pan_deg(self) -> float:
        return float(np.degrees(self.pan))

    @property
    def tilt_deg(self) -> float:
        return float(np.degrees(self.tilt))

    @property
    def roll_deg(self) -> float:
        return float(np.degrees(self.roll))


def _angles(a, name: str = "rotation angle") -> np.ndarray:
    """Finite angles (radians, any shape) of magnitude at most :data:`MAX_ANGLE`, else InputError."""
    a = as_finite(a, name)
    if a.size and np.abs(a).max() > MAX_ANGLE:
        raise InputError(f"{name} must be at most {MAX_ANGLE:g} rad in magnitude, "
                         f"got {a[np.abs(a) > MAX_ANGLE].flat[0]:g}")
    return a


def _axis_rotation(a, i: int, j: int) -> np.ndarray:
    """Rotation by ``a`` radians (any shape) in the plane of axes i, j: ``R[i, i] = R[j, j] = cos a``,
    ``R[j, i] = sin a = -R[i, j]``, 1 on the third axis; shape (..., 3, 3). Filled in place: nested ``np.stack``
    of the same entries cost 0.1 ms a call, and a rotation fit builds them some 50 times."""
    a = _angles(a)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3), dtype=c.dtype)
    k = 3 - i - j
    R[..., k, k] = 1.0
    R[..., i, i] = c
    R[..., j, j] = c
    R[..., j, i] = s
    R[..., i, j] = -s
    return R


def Rx(a) -> np.ndarray:
    """Rotation about x by ``a`` radians: ``[[1,0,0],[0,c,-s],[0,s,c]]``; shape (..., 3, 3)."""
    return _axis_rotation(a, 1, 2)


def Ry(a) -> np.ndarray:
    """Rotation about y by ``a`` radians: ``[[c,0,s],[0,1,0],[-s,0,c]]``; shape (..., 3, 3)."""
    return _axis_rotation(a, 2, 0)


def Rz(a) -> np.ndarray:
    """Rotation about z by ``a`` radians: ``[[c,-s,0],[s,c,0],[0,0,1]]``; shape (..., 3, 3)."""
    return _axis_rotation(a, 0, 1)


def base_from_camera(pan, tilt, roll=None) -> np.ndarray:
    """Camera-to-base rotation of the pan-tilt head, ``B(ψ, τ) = Ry(ψ) Rx(τ)`` (radians).

    ``d_base = base_from_camera(pan, tilt) @ d_cam``. Its transpose maps base rays to camera rays. With
    ``roll`` ρ (a camera turned about its optical axis, as the ``full`` motion of a rotation fit estimates):
    ``B = Ry(ψ) Rx(τ) Rz(ρ)``, positive ρ turning the image x axis towards the image y axis.

    >>> import numpy as np
    >>> np.round(base_from_camera(np.radians(90), 0) @ [0, 0, 1], 12)  # panned right: looks along +x
    array([1., 0., 0.])
    """
    B = Ry(pan) @ Rx(tilt)
    return B if roll is None else B @ Rz(roll)


#: a pan-tilt head's tilt is at most this many radians from level (straight up or down); in degrees at the edges
MAX_TILT = np.pi / 2
MAX_TILT_DEG = 90.0


def as_tilt(a, name: str = "tilt") -> np.ndarray:
    """Finite head tilt(s) in radians within +-pi/2 (:data:`MAX_TILT`), else InputError saying radians are expected.

    A tilt beyond straight up or down is no pose of a pan-tilt head: almost always degrees passed as radians
    (``tilt=-20`` is 1146 degrees), which would otherwise give a silent wrong answer.

    >>> float(as_tilt(-0.35))
    -0.35
    >>> try:
    ...     as_tilt(-20.0)
    ... except InputError as exc:
    ...     print(str(exc).split(": ")[1])
    angles are radians (was it degrees? np.radians(-20) = -0.349066)
    """
    a = as_finite(a, name)
    beyond = np.abs(a) > MAX_TILT * (1.0 + 1e-12)
    if beyond.any():
        bad = float(a[beyond].flat[0]) if a.ndim else float(a)
        raise InputError(f"{name} must be within +-pi/2 rad (straight up or down), got {bad:g}: angles are radians "
                         f"(was it degrees? np.radians({bad:g}) = {np.radians(bad):.6g})")
    return a


def pose_angles(pose, name: str = "pose") -> tuple[np.ndarray, np.ndarray]:
    """``(pan, tilt)`` of a head pose (radians): two finite scalars or arrays of broadcastable shapes, the tilt
    within +-pi/2 (:func:`as_tilt`).

    InputError naming ``name`` for anything else (a string, a mapping, a wrong length, non-finite values).

    >>> [float(a) for a in pose_angles((0.5, -0.1))]
    [0.5, -0.1]
    """
    try:
        ok = not isinstance(pose, (str, bytes, dict)) and len(pose) == 2
    except TypeError:
        ok = False
    if not ok:
        raise InputError(f"{name} must be (pan, tilt), got {pose!r}")
    pan, tilt = as_finite(pose[0], f"{name} pan"), as_tilt(pose[1], f"{name} tilt")
    try:
        np.broadcast_shapes(pan.shape, tilt.shape)
    except ValueError:
        raise InputError(f"{name} pan and tilt must be scalars or arrays of one length, got shapes {pan.shape} "
                         f"and {tilt.shape}") from None
    return pan, tilt


def relative_rotation(pan1, tilt1, pan2, tilt2) -> np.ndarray:
    """Rotation ``R12`` mapping camera-1 rays to camera-2 rays (radians).

    ``R12 = B(ψ2, τ2)^T B(ψ1, τ1) = Rx(-τ2) Ry(ψ1 - ψ2) Rx(τ1)``; pixels map by
    ``x2 ~ K R12 K^-1 x1``. Only when τ1 = 0 does it depend on the pan difference alone.
    """
    return np.swapaxes(base_from_camera(pan2, tilt2), -1, -2) @ base_from_camera(pan1, tilt1)


def pan_tilt_from_direction(d_base) -> tuple[np.ndarray, np.ndarray]:
    """Pan and tilt (radians) that point the optical axis along base-frame direction(s) ``d_base``.

    ``ψ = atan2(d_x, d_z)``, ``τ = atan2(-d_y, hypot(d_x, d_z))``; ``d_base`` has shape (..., 3).
    """
    d = as_finite(d_base, "direction")
    if d.ndim == 0 or d.shape[-1] != 3:
        raise InputError(f"directions must have shape (..., 3), got {tuple(d.shape)}")
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.arctan2(x, z), np.arctan2(-y, np.hypot(x, z))


def nearest_rotation(M) -> np.ndarray:
    """Nearest proper rotation (Frobenius norm) to ``M`` (..., 3, 3): ``U diag(1, 1, det(U V^T)) V^T``."""
    M = as_finite(M, "matrix")
    if M.ndim < 2 or M.shape[-2:] != (3, 3):
        raise InputError(f"matrices must have shape (..., 3, 3), got {tuple(M.shape)}")
    U, _, Vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(U @ Vt))
    d = np.where(d == 0, 1.0, d)
    U = U.copy()
    U[..., :, 2] *= d[..., None]
    return U @ Vt


def rotation_from_rotvec(rvec) -> np.ndarray:
    """Rodrigues: rotation matrix (..., 3, 3) from rotation vector(s) r (..., 3), angle θ = |r| (radians).

    ``R = cos θ I + A [r]x + B r r^T`` with ``A = sin θ / θ`` and ``B = (1 - cos θ) / θ^2 = (sin(θ/2) / (θ/2))^2 / 2``
    (both through ``np.sinc``: no cancellation near 0, exact at θ = 0), written out entry by entry so a stack
    needs no (..., 3, 3) matrix products.

    >>> import numpy as np
    >>> np.round(rotation_from_rotvec([0, 0, np.pi / 2]), 12)   # +90 deg about z: x -> y
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    r = as_float_array(rvec, "rotation vectors")
    if r.ndim == 0 or r.shape[-1] != 3:
        raise InputError(f"rotation vectors must have shape (..., 3), got {tuple(r.shape)}")
    _angles(r, "rotation vector components")
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    theta = np.sqrt(x * x + y * y + z * z)
    c = np.cos(theta)
    a = np.sinc(theta / np.pi)
    b = np.sinc(theta / (2 * np.pi))
    b = 0.5 * b * b
    ax, ay, az = a * x, a * y, a * z
    bx, by, bz = b * x, b * y, b * z
    bxy, bxz, byz = bx * y, bx * z, by * z
    R = np.empty(r.shape[:-1] + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 0, 2] = c + bx * x, bxy - az, bxz + ay
    R[..., 1, 0], R[..., 1, 1], R[..., 1, 2] = bxy + az, c + by * y, byz - ax
    R[..., 2, 0], R[..., 2, 1], R[..., 2, 2] = bxz - ay, byz + ax, c + bz * z
    return R


#: largest deviation of R^T R from I that :func:`rotvec_from_rotation` accepts as a rotation
ORTHO_TOL = 1e-6

#: rotations per block in :func:`rotvec_from_rotation` (its temporaries stay in the CPU cache)
_BLOCK = 4096


def rotvec_from_rotation(R, *, check: bool = True) -> np.ndarray:
    """Inverse Rodrigues: rotation vector(s) (..., 3) of proper rotation(s) (..., 3, 3), angle in [0, pi].

    Through the unit quaternion (w, v) = (cos θ/2, sin θ/2 axis), by Shepperd's method (J. Guidance Control
    1978): of ``4 w^2 = 1 + tr R`` and ``4 x^2 = 1 + 2 R00 - tr R`` (likewise y, z), the largest is used, and
    the other three components come from the skew part (``4 w x = R21 - R12``, ...) or the symmetric part
    (``4 x y = R01 + R10``, ...) divided by it, never by a small number: accurate near 0 (where the skew part
    carries the angle) and near pi (where the symmetric part carries the axis). Then ``θ = 2 atan2(|v|, |w|)``
    and ``r = θ sign(w) v / |v|``. The quaternion is never normalized (atan2 and v / |v| do not need it).
    At exactly pi, r and -r are the same rotation; which one is returned is unspecified.

    Raises InputError for a wrong shape, non-finite entries, a determinant <= 0 (a mirror is not a rotation) or
    columns that are not orthonormal to 1e-6 (:data:`ORTHO_TOL`). ``check=False`` skips the determinant and
    orthonormality tests, for rotations proper by construction (a decomposition's).

    >>> import numpy as np
    >>> np.round(rotvec_from_rotation(rotation_from_rotvec([0.1, -0.2, 0.3])), 12)
    array([ 0.1, -0.2,  0.3])
    """
    R = as_float_array(R, "rotation matrices")
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise InputError(f"rotation matrices must have shape (..., 3, 3), got {tuple(R.shape)}")
    flat = R.reshape(-1, 9)
    if not np.isfinite(flat).all():
        raise InputError("rotation matrices must be finite (got NaN or inf)")
    out = np.empty((len(flat), 3))
    edges = np.linspace(0, len(flat), max(1, len(flat) // _BLOCK) + 1).astype(np.intp)  # blocks of 1 to 2 _BLOCK
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):  # cache-sized blocks, not a loop over rotations
        _rotvec_block(flat[lo:hi], out[lo:hi], int(lo), check)
    return out.reshape(R.shape[:-2] + (3,))


def _rotvec_block(flat, out, lo: int, check: bool = True) -> None:
    """Shepperd's method (see :func:`rotvec_from_rotation`) on a block ``flat`` (n, 9) into ``out`` (n, 3)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = np.ascontiguousarray(flat.T)
    if check:
        _check_rotation_block(flat, r00, r01, r02, r10, r11, r12, r20, r21, r22, lo)
    _shepperd(out, r00, r01, r02, r10, r11, r12, r20, r21, r22)


def _check_rotation_block(flat, r00, r01, r02, r10, r11, r12, r20, r21, r22, lo: int) -> None:
    """InputError naming the first matrix of the block that is not a proper rotation (see rotvec_from_rotation)."""
    # orthonormal columns: R^T R = I to ORTHO_TOL (entries within [-1, 1] first, so no square overflows)
    off = np.abs(flat).max(axis=1) > 1.0 + ORTHO_TOL
    if not off.any():
        gram = (r00 * r00 + r10 * r10 + r20 * r20 - 1.0, r01 * r01 + r11 * r11 + r21 * r21 - 1.0,
                r02 * r02 + r12 * r12 + r22 * r22 - 1.0, r00 * r01 + r10 * r11 + r20 * r21,
                r00 * r02 + r10 * r12 + r20 * r22, r01 * r02 + r11 * r12 + r21 * r22)
        off = np.max(np.abs(np.stack(gram)), axis=0) > ORTHO_TOL
    with np.errstate(over="ignore", invalid="ignore"):  # entries far beyond 1 are refused just below anyway
        det = r00 * (r11 * r22 - r12 * r21) - r01 * (r10 * r22 - r12 * r20) + r02 * (r10 * r21 - r11 * r20)
    bad = ~(det > 0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(f"rotation matrix {lo + i} has determinant {det[i]:.6g}: not a proper rotation "
                         "(a mirrored matrix, or not a rotation at all)")
    if off.any():
        i = int(np.flatnonzero(off)[0])
        raise InputError(f"rotation matrix {lo + i} is not orthonormal (R^T R differs from I by more than "
                         f"{ORTHO_TOL:g}): not a rotation")


def _shepperd(out, r00, r01, r02, r10, r11, r12, r20, r21, r22) -> None:
    tr = r00 + r11 + r22
    skew = (r21 - r12, r02 - r20, r10 - r01)  # 4 w (x, y, z)
    sym = (r01 + r10, r02 + r20, r12 + r21)  # 4 (xy, xz, yz)
    diag = (1.0 + tr, 1.0 + 2.0 * r00 - tr, 1.0 + 2.0 * r11 - tr, 1.0 + 2.0 * r22 - tr)  # 4 (w^2, x^2, y^2, z^2)
    k = np.argmax(np.stack(diag), axis=0)  # the largest component: 0 = w, 1 = x, 2 = y, 3 = z
    # (x, y, z, w) times 4 q_k, q_k the largest component
    x = np.choose(k, (skew[0], diag[1], sym[0], sym[1]))
    y = np.choose(k, (skew[1], sym[0], diag[2], sym[2]))
    z = np.choose(k, (skew[2], sym[1], sym[2], diag[3]))
    w = np.choose(k, (diag[0], skew[0], skew[1], skew[2]))
    nv = np.sqrt(x * x + y * y + z * z)
    aw = np.abs(w)
    # f = 2 atan2(|v|, |w|) / |v|, which is 2 / |w| to rounding when |v| < 1e-8 |w| (also where |v|^2 underflows)
    large = nv > 1e-8 * aw
    f = np.divide(2.0, aw, out=np.empty_like(aw), where=~large)
    np.divide(2.0 * np.arctan2(nv, aw), nv, out=f, where=large)
    f *= np.where(w < 0, -1.0, 1.0)
    out[:, 0], out[:, 1], out[:, 2] = x * f, y * f, z * f


def wrap_angle(a):
    """Wrap radians to (-pi, pi] (InputError for non-finite angles)."""
    a = as_finite(a, "angle")
    w = np.mod(a + np.pi, 2 * np.pi) - np.pi
    return np.where(w == -np.pi, np.pi, w)


def wrap_deg(a):
    """Wrap degrees to (-180, 180] (InputError for non-finite angles)."""
    a = as_finite(a, "angle")
    w = np.mod(a + 180.0, 360.0) - 180.0
    return np.where(w == -180.0, 180.0, w)
