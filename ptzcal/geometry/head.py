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

import functools

import numpy as np

from ..errors import InputError
from .rotations import Rx, Ry, Rz, base_from_camera, wrap_angle
from .validate import as_choice, as_finite


def head_rotation(pan, tilt, tilt_axis_error=0.0, base_roll=0.0) -> np.ndarray:
    """Camera-to-base rotation ``Ry(ψ) Rz(δ) Rx(τ) Rz(ρ)`` of a head with errors (radians, broadcast);
    (..., 3, 3). ``d_base = head_rotation(...) @ d_cam``."""
    return Ry(pan) @ Rz(tilt_axis_error) @ Rx(tilt) @ Rz(base_roll)


def base_from_camera_of(pan, tilt, head_errors=(0.0, 0.0)) -> np.ndarray:
    """Camera-to-base rotation(s) (..., 3, 3) of a head with ``head_errors`` = (tilt-axis error δ, base roll ρ)
    radians: :func:`head_rotation`, and for the ideal head (0, 0) exactly ``rotations.base_from_camera`` (the
    same numbers bit for bit as before head errors existed)."""
    if is_ideal_head(head_errors):
        return base_from_camera(pan, tilt)
    return head_rotation(pan, tilt, *head_errors)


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


#: the generators of Rx, Ry, Rz
_GENERATORS = (_generator(Rx), _generator(Ry), _generator(Rz))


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
    Kx, Ky, Kz = _GENERATORS
    P, T = Ry(pan), Rx(tilt)
    D, Q = Rz(tilt_axis_error), Rz(base_roll)
    PD, TQ = P @ D, T @ Q
    B = PD @ TQ
    dB = np.stack([Ky @ B, PD @ T @ Kx @ Q, P @ D @ Kz @ TQ, B @ Kz], axis=1)
    return B, dB


def is_ideal_head(head_errors) -> bool:
    """True when the head errors (tilt-axis error δ, base roll ρ) are both exactly 0: the ideal head
    ``Ry(ψ) Rx(τ)``, whose numbers every command keeps bit for bit. The one test of it.

    >>> is_ideal_head((0.0, 0.0)), is_ideal_head((0.0, 1e-9))
    (True, False)
    """
    delta, rho = head_errors
    return not (delta or rho)


def as_head_errors(value, name: str = "head errors") -> tuple[float, float]:
    """(tilt-axis error δ, base roll ρ) radians, or their standard errors, as two finite floats; InputError naming
    ``name`` for anything else."""
    errors = as_finite(value, name)
    if errors.shape != (2,):
        raise InputError(f"{name} must be (tilt-axis error, base roll) radians, got shape {errors.shape}")
    return float(errors[0]), float(errors[1])


def head_readings(base_from_camera, head_errors=(0.0, 0.0)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The head's readings (pan ψ, tilt τ) and the roll r left over, radians, of camera-to-base rotation(s)
    ``B`` (..., 3, 3) of a head with ``head_errors`` = (δ, ρ): ``B = head_rotation(ψ, τ, δ, ρ) Rz(r)``, exact for a
    rotation the head can take. With a tilt-axis error the optical axis cannot point closer than δ to the pan
    axis: such a rotation gets the nearest readings (tilt ±90 deg) and a PtzcalWarning saying how many and how far
    their optical axis is off (:func:`unreachable_miss`).

    The optical axis ``B [0, 0, 1]`` gives ψ and τ (:func:`pose_from_direction`; ρ and r turn about it), and
    ``Rz(ρ + r) = (Ry(ψ) Rz(δ) Rx(τ))^T B`` the roll; for a rotation the head can take, r = 0. For the ideal head
    (0, 0) it is ``ψ = atan2(B02, B22)``, ``τ = atan2(-B12, hypot(B02, B22))``, ``r = atan2(B10, B11)``
    (``B = Ry(ψ) Rx(τ) Rz(r)``). Pan and r in (-pi, pi]; at τ = ±90 deg pan and roll share one axis.

    >>> import numpy as np
    >>> from ptzcal.geometry.rotations import Rz
    >>> errors = (np.radians(0.3), np.radians(-0.2))
    >>> B = head_rotation(0.4, np.radians(35), *errors) @ Rz(0.01)
    >>> np.round(np.degrees(head_readings(B, errors)), 9).tolist()
    [22.918311805, 35.0, 0.572957795]
    """
    B = as_finite(base_from_camera, "camera-to-base rotation")
    if B.ndim < 2 or B.shape[-2:] != (3, 3):
        raise InputError(f"camera-to-base rotations must have shape (..., 3, 3), got {B.shape}")
    delta, rho = head_errors
    if is_ideal_head(head_errors):
        pan = np.arctan2(B[..., 0, 2], B[..., 2, 2])
        tilt = np.arctan2(-B[..., 1, 2], np.hypot(B[..., 0, 2], B[..., 2, 2]))
        return pan, tilt, np.arctan2(B[..., 1, 0], B[..., 1, 1])
    pan, tilt = pose_from_direction(B[..., :, 2], delta)
    _warn_unreachable(unreachable_miss(B, delta))
    M = np.swapaxes(Ry(pan) @ Rz(delta) @ Rx(tilt), -1, -2) @ B            # Rz(ρ + r)
    return pan, tilt, wrap_angle(np.arctan2(M[..., 1, 0], M[..., 0, 0]) - rho)


#: an optical axis further than this (radians) from every one the head can take is warned about: not rounding
UNREACHABLE_TOLERANCE = 1e-9


def unreachable_miss(base_from_camera, tilt_axis_error) -> np.ndarray:
    """How far (radians, (...,)) the optical axis ``B [0, 0, 1]`` of camera-to-base rotation(s) ``B`` (..., 3, 3) is
    from the nearest one a head with tilt-axis error δ can take: those make at least ``90° - |δ|`` with the pan
    axis (the tilt axis leans by δ), so ``max(0, asin(|d_y|) - (90° - |δ|))`` for the unit axis d; 0 for the ideal
    head.

    >>> import numpy as np
    >>> from ptzcal.geometry.rotations import Rx
    >>> round(float(np.degrees(unreachable_miss(Rx(np.radians(-90.0)), np.radians(0.3)))), 9)  # straight up
    0.3
    """
    d = np.asarray(base_from_camera, dtype=np.float64)[..., :, 2]
    up = np.abs(d[..., 1]) / np.linalg.norm(d, axis=-1)
    return np.maximum(0.0, np.arcsin(np.clip(up, 0.0, 1.0)) - (np.pi / 2 - abs(float(tilt_axis_error))))


def _warn_unreachable(miss) -> None:
    """PtzcalWarning naming how many rotations the head cannot take and how far off their nearest readings are."""
    far = np.asarray(miss) > UNREACHABLE_TOLERANCE
    if far.any():
        import warnings

        from ..errors import PtzcalWarning

        warnings.warn(f"{int(far.sum())} of {far.size} rotation(s) point closer to the pan axis than the head can "
                      "(its tilt axis leans by the tilt-axis error): their readings are the nearest the head "
                      f"reaches, tilt +-90 deg, with the optical axis up to {np.degrees(np.max(miss)):.3g} deg off",
                      PtzcalWarning, stacklevel=3)


def _vee(S) -> np.ndarray:
    """The vector ω (..., 3) of a skew matrix ``[ω]x`` (..., 3, 3)."""
    return np.stack([S[..., 2, 1], S[..., 0, 2], S[..., 1, 0]], axis=-1)


def head_readings_jacobian(base_from_camera, head_errors=(0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """:func:`head_readings` of ``B`` (N, 3, 3) as (N, 3) (pan, tilt, roll) and its Jacobian (N, 3, 5): columns 0-2
    with respect to a base-frame rotation vector e of ``B`` (``B -> exp([e]x) B``), columns 3-4 with respect
    to the head errors (δ, ρ) at fixed ``B``; radians.

    With ``ω_p = vee(dB/dp B^T)`` (:func:`head_rotation_derivatives`) the readings' changes satisfy
    ``ω_ψ dψ + ω_τ dτ + ω_ρ dr + ω_δ dδ + ω_ρ dρ = e``: ``W = [ω_ψ ω_τ ω_ρ]`` gives ``d(ψ, τ, r)/de = W^-1``,
    ``d/dδ = -W^-1 ω_δ`` and ``d/dρ = (0, 0, -1)``. W is singular at τ = ±90 deg (pan and roll about one axis):
    those rows are nan there.

    >>> import numpy as np
    >>> from ptzcal.geometry.rotations import rotation_from_rotvec
    >>> B = head_rotation(0.4, 0.6, 0.01, -0.02)[None]
    >>> a, J = head_readings_jacobian(B, (0.01, -0.02))
    >>> e = np.array([1e-7, -2e-7, 3e-7])
    >>> moved = np.stack(head_readings(rotation_from_rotvec(e) @ B[0], (0.01, -0.02)))
    >>> bool(np.allclose(moved - a[0], J[0, :, :3] @ e, atol=1e-12))
    True
    """
    B = np.asarray(base_from_camera, dtype=np.float64).reshape(-1, 3, 3)
    pan, tilt, roll = head_readings(B, head_errors)
    delta, rho = head_errors
    H, dH = head_rotation_derivatives(pan, tilt, delta, rho + roll)
    omega = _vee(dH @ np.swapaxes(H, -1, -2)[:, None])                       # (N, 4, 3): ψ, τ, δ, ρ
    W = np.stack([omega[:, 0], omega[:, 1], omega[:, 3]], axis=-1)          # (N, 3, 3)
    singular = ~(np.abs(np.linalg.det(W)) > 1e-12)
    W[singular] = np.eye(3)
    W_inv = np.linalg.inv(W)
    W_inv[singular] = np.nan
    J = np.zeros((len(B), 3, 5))
    J[:, :, :3] = W_inv
    J[:, :, 3] = -np.einsum("nij,nj->ni", W_inv, omega[:, 2])
    J[:, 2, 4] = -1.0
    return np.stack([pan, tilt, roll], axis=-1), J


def head_error_motion(pan, tilt, head_errors=(0.0, 0.0)) -> np.ndarray:
    """Base-frame rotation vectors (3, 2) by which the camera of the head at readings (pan, tilt) turns per radian of
    the tilt-axis error δ and of the base roll ρ (the readings held): ``vee(dB/dδ B^T)``, ``vee(dB/dρ B^T)``.

    A rotation tracked from a frame whose readings are known, ``B_k = B(ψ0, τ0; δ, ρ) Q_k`` (Q_k measured), turns
    with it, so the readings of B_k move by ``J_e Ω + J_err`` per radian of the errors
    (:func:`head_readings_jacobian`'s columns), which is 0 at the start frame itself.
    """
    return _head_error_motion(float(pan), float(tilt), *(float(e) for e in head_errors)).copy()


@functools.lru_cache(maxsize=64)
def _head_error_motion(pan: float, tilt: float, delta: float, rho: float) -> np.ndarray:
    """:func:`head_error_motion`, once per start pose (a tracker asks at every frame)."""
    H, dH = head_rotation_derivatives(pan, tilt, delta, rho)
    return _vee(dH[0, 2:] @ H[0].T).T


def tracked_error_jacobian(J, start_pan, start_tilt, head_errors=(0.0, 0.0)) -> np.ndarray:
    """How the readings (N, 3) of rotations tracked from a start frame at readings (``start_pan``, ``start_tilt``)
    move per radian of the head errors (δ, ρ): (N, 3, 2) ``J_e Ω + J_err`` from :func:`head_readings_jacobian`'s
    ``J`` (N, 3, 5) and :func:`head_error_motion` (the start frame's rotation moves with the errors, its readings
    held, and every rotation tracked from it with it)."""
    J = np.asarray(J, dtype=np.float64)
    return J[:, :, :3] @ head_error_motion(start_pan, start_tilt, head_errors) + J[:, :, 3:]


def readings_covariance(J, rotation_cov, start_pan, start_tilt, head_errors=(0.0, 0.0),
                        head_error_se=(0.0, 0.0)) -> np.ndarray:
    """Covariance (N, 3, 3) of the (pan, tilt, roll) readings of rotations tracked from a start frame at readings
    (``start_pan``, ``start_tilt``), from :func:`head_readings_jacobian`'s ``J`` (N, 3, 5), the covariance
    ``rotation_cov`` (N, 3, 3) of the rotations' base-frame rotation vectors relative to the start frame, and the
    head errors' standard errors (radians, taken as independent of the rotations): ``J_e C J_e^T + G S G^T``
    with G from :func:`tracked_error_jacobian` and ``S = diag(se^2)``."""
    J = np.asarray(J, dtype=np.float64)
    J_e = J[:, :, :3]
    cov = J_e @ np.asarray(rotation_cov, dtype=np.float64) @ np.swapaxes(J_e, -1, -2)
    if any(head_error_se):
        G = tracked_error_jacobian(J, start_pan, start_tilt, head_errors)
        cov = cov + (G * np.square(head_error_se)) @ np.swapaxes(G, -1, -2)
    return cov


def first_tilt_motion(tilt1, head_errors=(0.0, 0.0)) -> np.ndarray:
    """Base-frame rotation vector (3,) by which a first image at readings (0, ``tilt1``) turns per radian of its tilt
    reading: ``vee(dB/dτ B^T)`` of :func:`head_rotation` there. Images posed relative to it turn with it, so their
    readings relative to it move by ``J_e ω - (0, 1, 0)`` per radian of ``tilt1`` (:func:`readings_from_ideal_angles`
    with ``first_tilt=True``)."""
    H, dH = head_rotation_derivatives(0.0, float(tilt1), *(float(e) for e in head_errors))
    return _vee(dH[0, 1] @ H[0].T)


def readings_from_ideal_angles(pan, tilt, roll, tilt1, head_errors,
                               first_tilt: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The head readings of images posed relative to a first image at readings (0, ``tilt1``), from their poses
    as an ideal head's absolute angles ``pan``, ``tilt``, ``roll`` (N,) radians (``B_ideal = Ry Rx Rz``). Returns
    (pan, tilt - tilt1, roll) (N, 3), their Jacobian (N, 3, 3) with respect to the ideal angles and (N, 3, 2)
    with respect to the head errors (δ, ρ), radians.

    The images' relative rotations ``B_1^T B_k`` are what was measured, so the first image is the real head's
    ``B_1 = B(0, tilt1; δ, ρ)`` and image k's rotation ``B_k = G B_ideal`` with ``G = B_1 Rx(tilt1)^T``; its
    readings are :func:`head_readings`. A change of the ideal angles turns ``B_ideal`` by ``W = [ω_ψ ω_τ ω_r]``
    (the inverse of the ideal head's :func:`head_readings_jacobian`), ``B_k`` by ``G W``; the head errors move the
    readings as :func:`tracked_error_jacobian` says (0 for the first image). ``first_tilt``: the last Jacobian has a
    third column, the readings' change per radian of ``tilt1`` with the measured relative rotations held
    (:func:`first_tilt_motion`), for an uncertain first tilt reading.

    >>> import numpy as np
    >>> errors = (np.radians(0.3), np.radians(-0.2))
    >>> B = head_rotation(np.radians(30.0), np.radians(35.0), *errors)    # the real head turned right by 30 deg
    >>> B1 = head_rotation(0.0, np.radians(35.0), *errors)
    >>> ideal = np.array(head_readings(Rx(np.radians(35.0)) @ B1.T @ B))  # the same images as an ideal head
    >>> np.round(np.degrees(ideal), 3).tolist()                             # tilted 0.068 deg, rolled
    [30.013, 35.068, 0.023]
    >>> a, _, _ = readings_from_ideal_angles(*ideal[:, None], np.radians(35.0), errors)
    >>> np.round(np.degrees(a[0]), 9).tolist()
    [30.0, 0.0, 0.0]
    """
    pan, tilt, roll = (np.atleast_1d(np.asarray(a, dtype=np.float64)) for a in (pan, tilt, roll))
    B_ideal = base_from_camera(pan, tilt, roll)
    G = head_rotation(0.0, tilt1, *head_errors) @ Rx(tilt1).T
    readings, J = head_readings_jacobian(G @ B_ideal, head_errors)
    readings[:, 1] -= tilt1
    W = np.linalg.inv(head_readings_jacobian(B_ideal)[1][:, :, :3])
    J_errors = tracked_error_jacobian(J, 0.0, tilt1, head_errors)
    if first_tilt:
        J_tilt1 = J[:, :, :3] @ first_tilt_motion(tilt1, head_errors)
        J_tilt1[:, 1] -= 1.0
        J_errors = np.concatenate([J_errors, J_tilt1[:, :, None]], axis=2)
    return readings, J[:, :, :3] @ G @ W, J_errors


#: the readings a head motion holds at the first image's: pan holds tilt and roll, pan-tilt the roll
_HELD = {"pan": (1, 2), "pan-tilt": (2,), "full": ()}


#: a held reading further than this many standard errors from the first image's: the motion does not hold it
HELD_LIMIT_SE = 5.0


def _check_held(a, cov, held, motion: str) -> None:
    """PtzcalWarning naming the readings ``motion`` holds that the fit puts beyond :data:`HELD_LIMIT_SE` standard
    errors (the fit's and the head errors': a head error off by its SE moves a held reading too) and 0.001 deg from
    the first image's: the data contradict the motion."""
    import warnings

    from ..errors import PtzcalWarning

    se = np.sqrt(np.diag(cov)[held])
    off = [f"image {i // 3 + 2} {('pan', 'tilt', 'roll')[i % 3]} {np.degrees(v):+.4f} deg (+-{np.degrees(e):.2g})"
           for i, v, e in zip(held, a[held], se, strict=True) if abs(v) > max(HELD_LIMIT_SE * e, np.radians(1e-3))]
    if off:
        wider = "pan-tilt or full" if motion == "pan" else "full"
        warnings.warn(f"the {motion} motion holds what the head's readings moved: {', '.join(off)}; the readings "
                      f"are given as if it had not: use --motion {wider}", PtzcalWarning, stacklevel=3)


def _held_rows(M, cov, check_cov, held, shown: int) -> list[dict]:
    """What the held-reading check can see and what it cannot, per held reading (degrees): the move it warns
    beyond (:data:`HELD_LIMIT_SE` of ``check_cov``'s SE, at least 0.001 deg), how far a real move of the held
    reading shifts the same image's reported readings per degree (``M``'s column: the conditioning takes such a
    move for fit noise), and the move that shifts one of them by its standard error (``cov``'s, final)."""
    names, rows = ("pan", "tilt", "roll"), []
    for h in held:
        m, shifts = h // 3, {}
        for i in range(shown):
            shifts[f"{names[i]}_deg"] = float(M[3 * m + i, h])
        one_se = min((np.sqrt(cov[3 * m + i, 3 * m + i]) / abs(M[3 * m + i, h]) for i in range(shown)
                      if M[3 * m + i, h]), default=np.inf)
        rows.append({"image": int(m + 2), "reading": names[h % 3],
                     "warned_beyond_deg": float(np.degrees(max(HELD_LIMIT_SE * np.sqrt(check_cov[h, h]),
                                                               np.radians(1e-3)))),
                     "shift_per_deg": shifts, "one_se_shift_at_deg": float(np.degrees(one_se))})
    return rows


def fit_in_head_readings(fit, head_errors, head_error_se=(0.0, 0.0), motion: str = "full", tilt1_se: float = 0.0,
                         held_report: list | None = None):
    """A copy of a rotation fit of the ``full`` motion (``ptzcal.geometry.rotation_fit.RotationFit`` or
    ``ptzcal.geometry.zoom_pair.ZoomRotationFit``: ``tilt1``, ``images`` 1.. posed relative to the first as an
    ideal head's (ψ, τ - τ1, ρ), ``covariance`` of those three per image first) whose images' pan, tilt, roll and
    standard errors are the readings of a head with ``head_errors`` (:func:`readings_from_ideal_angles`), their
    covariance with the head errors' standard errors ``head_error_se`` (taken as independent of the fit's).

    ``motion`` ``pan`` or ``pan-tilt``: the head held its tilt and roll, or its roll, so those readings are fixed
    at the first image's and the others take what the fit says about them: the fit's Gaussian conditioned on the
    held readings being 0 (``a - C_ah C_hh^-1 a_h``, ``C - C_ah C_hh^-1 C_ha``, jointly over the images), the
    first-order fit of that motion in the real head's readings (an ideal head's pan or pan-tilt motion is not the
    real head's); the head errors then move that estimate through the same map, and so does the first image's tilt
    reading when ``tilt1_se`` (radians, e.g. a device tilt's through the unit mapping) is given: its standard error
    enters the covariance through the readings' Jacobian in ``tilt1``. The copy's motion is ``motion``.
    The fit's other parameters (focal lengths, principal point) are conditioned with the readings, jointly: they
    move by ``-C_xh C_hh^-1 a_h`` and take the conditioned standard errors, and ``covariance`` is the copy's, of
    all of them. A held reading the fit puts beyond :data:`HELD_LIMIT_SE` standard errors from 0 is warned about
    (PtzcalWarning: the data contradict the motion). It cannot see a smaller real move, which the conditioning
    takes for fit noise and passes on to the other readings (after 30° of pan at 35° of tilt, pan by several of its
    standard errors per 0.01° of real tilt): ``held_report``, a list, receives per held reading the move it warns
    beyond, the shift per degree of real move and the move that shifts a reported reading by its SE
    (:func:`_held_rows`, degrees).
    """
    import dataclasses

    as_choice(motion, tuple(_HELD), "motion")
    name = "motion" if hasattr(fit, "motion") else "model"
    if getattr(fit, name) != "full" or fit.covariance is None:
        raise InputError(f"head readings need a fit of the full motion with its covariance, got {getattr(fit, name)}")
    images, tilt1 = fit.images[1:], float(fit.tilt1)
    n = len(images)
    a, J_angles, J_errors = readings_from_ideal_angles([im.pan for im in images], [tilt1 + im.tilt for im in images],
                                                       [im.roll for im in images], tilt1, head_errors, first_tilt=True)
    head_error_se = (*head_error_se, tilt1_se)                       # the errors' and the first tilt's, independent
    Jb = np.eye(len(fit.covariance))  # the angles' block: the readings' Jacobian; the rest (focal, centre) kept
    for m in range(n):  # a handful of images: the block-diagonal Jacobian of the readings in the angles
        Jb[3 * m:3 * m + 3, 3 * m:3 * m + 3] = J_angles[m]
    cov = Jb @ fit.covariance @ Jb.T                                  # readings, then the shared parameters
    rest = len(cov) - 3 * n
    G = np.vstack([J_errors.reshape(3 * n, 3), np.zeros((rest, 3))])
    a = np.concatenate([a.ravel(), np.zeros(rest)])                   # the shared parameters: their change
    held = np.array([3 * m + i for m in range(n) for i in _HELD[motion]], dtype=int)
    if len(held):  # the held readings' estimate is 0: a -> M a with M = I - C_ah C_hh^-1 P_h (the fit's C only)
        check_cov = cov + (G * np.square(head_error_se)) @ G.T
        _check_held(a, check_cov, held, motion)
        M = np.eye(len(cov))
        M[:, held] -= np.linalg.solve(cov[np.ix_(held, held)], cov[held]).T
        a, cov, G = M @ a, M @ cov @ M.T, M @ G
        a[held] = 0.0
    cov = cov + (G * np.square(head_error_se)) @ G.T
    se = np.sqrt(np.maximum(np.diag(cov), 0))
    shown = 3 - len(_HELD[motion])                                    # the angles the motion reports
    if held_report is not None and len(held):
        held_report.extend(_held_rows(M, cov, check_cov, held, shown))
    out = [fit.images[0]] + [dataclasses.replace(
        im, pan=float(r[0]), tilt=float(r[1]), roll=float(r[2]), pan_se=float(s[0]),
        tilt_se=float(s[1]) if shown > 1 else None, roll_se=float(s[2]) if shown > 2 else None)
        for im, r, s in zip(images, a[:3 * n].reshape(n, 3), se[:3 * n].reshape(n, 3), strict=True)]
    fit = _with_shared(fit, out, a[3 * n:], cov, n)
    return dataclasses.replace(fit, **{name: motion})


def _with_shared(fit, images, change, cov, n: int):
    """A copy of ``fit`` with ``images`` and its shared parameters (after the angles of its ``n`` images in
    ``cov``) moved by ``change`` with the standard errors of ``cov``, which it keeps: the focal length and the
    principal point of a ``RotationFit``, the focal length per image (and the ratios) of a ``ZoomRotationFit``."""
    import dataclasses

    se = np.sqrt(np.maximum(np.diag(cov)[3 * n:], 0))
    if not len(change):
        return dataclasses.replace(fit, images=images, covariance=cov)
    if hasattr(fit, "intrinsics"):                                    # RotationFit: [focal] [ox, oy]
        intr, shared, k = fit.intrinsics, dict(fit.standard_errors), 0
        if fit.focal_estimated:
            intr = intr.replace(fx=intr.fx + change[0], fy=intr.fy + change[0])
            shared["focal_px"], k = float(se[0]), 1
        if fit.center_estimated:
            intr = intr.replace(ox=intr.ox + change[k], oy=intr.oy + change[k + 1])
            shared["ox"], shared["oy"] = float(se[k]), float(se[k + 1])
        return dataclasses.replace(fit, images=images, intrinsics=intr, standard_errors=shared, covariance=cov)
    from .zoom_pair import _focal_ratios  # ZoomRotationFit: a focal length per image

    f = np.array([im.focal_px for im in images]) + change
    ratio, ratio_se = _focal_ratios(cov, f, 3 * n, True)
    images = [dataclasses.replace(im, focal_px=float(f[m]), focal_se=float(se[m]), focal_ratio=float(ratio[m]),
                                  focal_ratio_se=ratio_se[m]) for m, im in enumerate(images)]
    return dataclasses.replace(fit, images=images, covariance=cov)
