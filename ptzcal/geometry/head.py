"""A pan-tilt head with its own errors: a tilt axis not orthogonal to the pan axis, and a base roll.

The ideal head (docs/conventions.md) is ``B(ψ, τ) = Ry(ψ) Rx(τ)`` (camera-to-base). A real head has

- a **tilt-axis error** δ: the tilt axis, in the panned frame, is ``Rz(δ) [1, 0, 0]`` instead of the
  x axis, so it leans by δ towards the pan axis (``cos(angle between the axes) = sin δ``);
- a **base roll** ρ: the camera image is rolled by ρ about the optical axis relative to the head, so that
  at tilt 0 a pan moves the scene along image lines tilted by ρ (what a base mounted off level about the
  line of sight looks like in the camera's own images; positive ρ turns the image x axis towards the
  image y axis, as ptzcal's roll).

``B(ψ, τ; δ, ρ) = Ry(ψ) Rz(δ) Rx(τ) Rz(ρ)``; with δ = ρ = 0 it is the ideal head. Both errors are
visible in images of a sweep that pans at several tilts (relative rotations ``B_j^T B_i`` depend on
them). A rotation of the whole base relative to gravity is not: it cancels in every ``B_j^T B_i``.

Example
-------
>>> import numpy as np
>>> from ptzcal.geometry.rotations import Rx, Ry
>>> bool(np.allclose(head_rotation(0.3, -0.1), Ry(0.3) @ Rx(-0.1)))
True
>>> axis = tilt_axis_in_base(0.0, np.radians(0.5))  # leans 0.5 deg towards the pan axis (+y)
>>> round(float(np.degrees(np.arcsin(axis[1]))), 9)
0.5
"""

from __future__ import annotations

import numpy as np

from .rotations import Rx, Ry, Rz, base_from_camera, wrap_angle


def head_rotation(pan, tilt, tilt_axis_error=0.0, base_roll=0.0) -> np.ndarray:
    """Camera-to-base rotation ``Ry(ψ) Rz(δ) Rx(τ) Rz(ρ)`` of a head with errors (radians, broadcast);
    (..., 3, 3). ``d_base = head_rotation(...) @ d_cam``."""
    return Ry(pan) @ Rz(tilt_axis_error) @ Rx(tilt) @ Rz(base_roll)


def base_from_camera_of(pan, tilt, head_errors=(0.0, 0.0)) -> np.ndarray:
    """Camera-to-base rotation(s) (..., 3, 3) of a head with ``head_errors`` = (tilt-axis error δ, base roll ρ)
    radians: :func:`head_rotation`, and for the ideal head (0, 0) exactly ``rotations.base_from_camera`` (the
    same numbers bit for bit as before head errors existed)."""
    delta, rho = head_errors
    if delta or rho:
        return head_rotation(pan, tilt, delta, rho)
    return base_from_camera(pan, tilt)


def pose_from_direction(d_base, tilt_axis_error=0.0) -> tuple[np.ndarray, np.ndarray]:
    """The head pose (pan, tilt) whose optical axis ``head_rotation(pan, tilt, δ, ρ) [0, 0, 1]`` points along the
    base-frame directions ``d_base`` (N, 3) (any length), radians, pan in (-pi, pi].

    The base roll ρ turns the image about the optical axis and does not move it. With ``v = Rz(δ) Rx(τ) ẑ =
    (sin δ sin τ, -cos δ sin τ, cos τ)`` and ``Ry(ψ)`` adding ψ to the azimuth ``atan2(x, z)`` and keeping y:
    ``τ = asin(-d_y / (|d| cos δ))`` and ``ψ = atan2(d_x, d_z) - atan2(sin δ sin τ, cos τ)``. A direction
    steeper than the tilt axis allows (|d_y| > |d| cos δ) gets the nearest tilt, +-90 deg.

    >>> import numpy as np
    >>> d = head_rotation(0.4, -0.3, np.radians(0.5), 0.2) @ [0.0, 0.0, 1.0]
    >>> np.round(pose_from_direction(d[None], np.radians(0.5)), 12).ravel().tolist()
    [0.4, -0.3]
    """
    d = np.asarray(d_base, dtype=np.float64)
    norm = np.linalg.norm(d, axis=-1)
    tilt = np.arcsin(np.clip(-d[..., 1] / (norm * np.cos(tilt_axis_error)), -1.0, 1.0))
    pan = np.arctan2(d[..., 0], d[..., 2]) - np.arctan2(np.sin(tilt_axis_error) * np.sin(tilt), np.cos(tilt))
    return wrap_angle(pan), tilt


def tilt_axis_in_base(pan, tilt_axis_error) -> np.ndarray:
    """Unit direction (..., 3) of the tilt axis in the base frame: ``Ry(ψ) Rz(δ) [1, 0, 0]``."""
    return (Ry(pan) @ Rz(tilt_axis_error))[..., :, 0]


def relative_head_rotation(pose1, pose2, tilt_axis_error=0.0, base_roll=0.0) -> np.ndarray:
    """``R12 = B2^T B1`` (camera-1 rays to camera-2 rays) for poses ``(pan, tilt)`` in radians."""
    B1 = head_rotation(pose1[0], pose1[1], tilt_axis_error, base_roll)
    B2 = head_rotation(pose2[0], pose2[1], tilt_axis_error, base_roll)
    return np.swapaxes(B2, -1, -2) @ B1


def _generator(rot) -> np.ndarray:
    """The generator K of an elementary rotation, ``R(a) = exp(a K)``: ``(R(pi/2) - R(-pi/2)) / 2`` exactly."""
    return (rot(np.pi / 2) - rot(-np.pi / 2)) / 2


def head_rotation_derivatives(pan, tilt, tilt_axis_error=0.0, base_roll=0.0) -> tuple[np.ndarray, np.ndarray]:
    """The head rotation ``B`` (N, 3, 3) of :func:`head_rotation` and its derivatives (N, 4, 3, 3) with respect to
    (pan ψ, tilt τ, tilt-axis error δ, base roll ρ), radians; ``pan`` and ``tilt`` (N,), the errors scalars.

    Each factor is ``exp(a K)``, so ``d/da exp(a K) = exp(a K) K`` (K from :func:`_generator`, exact).

    >>> import numpy as np
    >>> B, dB = head_rotation_derivatives(np.array([0.3]), np.array([-0.2]), 0.01, -0.02)
    >>> h = 1e-6
    >>> num = (head_rotation(0.3, -0.2 + h, 0.01, -0.02) - head_rotation(0.3, -0.2 - h, 0.01, -0.02)) / (2 * h)
    >>> bool(np.allclose(dB[0, 1], num, atol=1e-9))
    True
    """
    pan, tilt = np.atleast_1d(np.asarray(pan, dtype=np.float64)), np.atleast_1d(np.asarray(tilt, dtype=np.float64))
    Kx, Ky, Kz = _generator(Rx), _generator(Ry), _generator(Rz)
    P, T = Ry(pan), Rx(tilt)
    D, Q = Rz(tilt_axis_error), Rz(base_roll)
    PD, TQ = P @ D, T @ Q
    B = PD @ TQ
    dB = np.stack([Ky @ B, PD @ T @ Kx @ Q, P @ D @ Kz @ TQ, B @ Kz], axis=1)
    return B, dB
