"""Rotations and the pan-tilt head, in the conventions of ``docs/conventions.md``.

Camera frame: x right, y down, z forward (OpenCV). Pan ψ turns about the camera's vertical axis (y):
positive pan turns the optical axis towards +x (right). Tilt τ turns about the camera's horizontal
axis (x): positive tilt turns the optical axis up (towards -y).

The head pans about its fixed vertical axis, then tilts about the panned horizontal axis, so the
camera-to-base rotation is ``B(ψ, τ) = Ry(ψ) Rx(τ)`` (:func:`R_base_cam`). With the OpenCV frame,
``Rx(τ) [0, 0, 1] = [0, -sin τ, cos τ]``: positive tilt looks up, as it should.

All functions take radians and accept scalars or arrays (broadcast), returning (..., 3, 3).
"""

from __future__ import annotations

import numpy as np


def Rx(a) -> np.ndarray:
    """Rotation about x by ``a`` radians: ``[[1,0,0],[0,c,-s],[0,s,c]]``; shape (..., 3, 3)."""
    a = np.asarray(a, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def Ry(a) -> np.ndarray:
    """Rotation about y by ``a`` radians: ``[[c,0,s],[0,1,0],[-s,0,c]]``; shape (..., 3, 3)."""
    a = np.asarray(a, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def Rz(a) -> np.ndarray:
    """Rotation about z by ``a`` radians: ``[[c,-s,0],[s,c,0],[0,0,1]]``; shape (..., 3, 3)."""
    a = np.asarray(a, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def R_base_cam(pan, tilt) -> np.ndarray:
    """Camera-to-base rotation of the pan-tilt head, ``B(ψ, τ) = Ry(ψ) Rx(τ)`` (radians).

    ``d_base = R_base_cam(pan, tilt) @ d_cam``. Its transpose maps base rays to camera rays.

    >>> import numpy as np
    >>> np.round(R_base_cam(np.radians(90), 0) @ [0, 0, 1], 12)  # panned right: looks along +x
    array([1., 0., 0.])
    """
    return Ry(pan) @ Rx(tilt)


def relative_rotation(pan1, tilt1, pan2, tilt2) -> np.ndarray:
    """Rotation ``R12`` mapping camera-1 rays to camera-2 rays (radians).

    ``R12 = B(ψ2, τ2)^T B(ψ1, τ1) = Rx(-τ2) Ry(ψ1 - ψ2) Rx(τ1)``; pixels map by
    ``x2 ~ K R12 K^-1 x1``. Only when τ1 = 0 does it depend on the pan difference alone.
    """
    return np.swapaxes(R_base_cam(pan2, tilt2), -1, -2) @ R_base_cam(pan1, tilt1)


def pan_tilt_from_direction(d_base) -> tuple[np.ndarray, np.ndarray]:
    """Pan and tilt (radians) that point the optical axis along base-frame direction(s) ``d_base``.

    ``ψ = atan2(d_x, d_z)``, ``τ = atan2(-d_y, hypot(d_x, d_z))``; ``d_base`` has shape (..., 3).
    """
    d = np.asarray(d_base, dtype=np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.arctan2(x, z), np.arctan2(-y, np.hypot(x, z))


def nearest_rotation(M) -> np.ndarray:
    """Nearest proper rotation (Frobenius norm) to ``M`` (..., 3, 3): ``U diag(1, 1, det(U V^T)) V^T``."""
    U, _, Vt = np.linalg.svd(np.asarray(M, dtype=np.float64))
    d = np.sign(np.linalg.det(U @ Vt))
    d = np.where(d == 0, 1.0, d)
    U = U.copy()
    U[..., :, 2] *= d[..., None]
    return U @ Vt


def rotation_from_rotvec(rvec) -> np.ndarray:
    """Rodrigues: rotation matrix (..., 3, 3) from rotation vector(s) (..., 3), angle = norm (radians)."""
    r = np.asarray(rvec, dtype=np.float64)
    theta = np.linalg.norm(r, axis=-1)
    small = theta < 1e-12
    safe = np.where(small, 1.0, theta)
    k = r / safe[..., None]
    K = np.zeros(r.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2] = -k[..., 2], k[..., 1]
    K[..., 1, 0], K[..., 1, 2] = k[..., 2], -k[..., 0]
    K[..., 2, 0], K[..., 2, 1] = -k[..., 1], k[..., 0]
    s = np.sin(theta)[..., None, None]
    c = (1 - np.cos(theta))[..., None, None]
    R = np.eye(3) + s * K + c * (K @ K)
    # first order for tiny angles: I + [r]x
    Kr = np.zeros_like(K)
    Kr[..., 0, 1], Kr[..., 0, 2] = -r[..., 2], r[..., 1]
    Kr[..., 1, 0], Kr[..., 1, 2] = r[..., 2], -r[..., 0]
    Kr[..., 2, 0], Kr[..., 2, 1] = -r[..., 1], r[..., 0]
    return np.where(small[..., None, None], np.eye(3) + Kr, R)


def rotvec_from_rotation(R) -> np.ndarray:
    """Inverse Rodrigues: rotation vector(s) (..., 3) of proper rotation(s) (..., 3, 3).

    Uses scipy's quaternion-based conversion, accurate near 0 and near 180 degrees.
    """
    from scipy.spatial.transform import Rotation

    R = np.asarray(R, dtype=np.float64)
    flat = R.reshape(-1, 3, 3)
    out = Rotation.from_matrix(flat).as_rotvec()
    return out.reshape(R.shape[:-2] + (3,))


def wrap_angle(a):
    """Wrap radians to (-pi, pi]."""
    a = np.asarray(a, dtype=np.float64)
    w = np.mod(a + np.pi, 2 * np.pi) - np.pi
    return np.where(w == -np.pi, np.pi, w)


def wrap_deg(a):
    """Wrap degrees to (-180, 180]."""
    a = np.asarray(a, dtype=np.float64)
    w = np.mod(a + 180.0, 360.0) - 180.0
    return np.where(w == -180.0, 180.0, w)
