"""The camera in its world: the mount, pixels to the ground, aiming at world points, footprints, image Jacobians.

Conventions (docs/conventions.md, "The world frame", "The mount"): a right-handed world in metres with z up
(east, north, up for geographic data). The mount is the camera centre ``position`` (3,) and the rotation
``world_from_base`` of the head's base; with ``W0 = [[1,0,0],[0,0,1],[0,-1,0]]`` (a level camera looking north)::

    world_from_base   = Rz(-heading) W0 Rx(elevation) Rz(roll)
    world_from_camera = world_from_base B(pan, tilt),      B = Ry(pan) Rz(δ) Rx(tilt) Rz(ρ)   (geometry.head)
    X_cam             = world_from_camera^T (X - position)

with the head's own errors ``Mount.head_errors`` = (tilt-axis error δ, base roll ρ), (0, 0) for the ideal head
``B = Ry(pan) Rx(tilt)`` (rotations.base_from_camera). Every function here goes through :func:`world_from_camera`,
so each applies them: projections, pixel rays, the ground, footprints, image Jacobians and the aim
(:func:`aim_at_world`, the closed-form inverse :func:`ptzcal.geometry.head.pose_from_direction`).

Everything is radians and metres, vectorized over points (arrays (N, 3) of world points, (N, 2) of pixels);
pixels are undistorted through the intrinsics' distortion before ``K^-1`` and distorted after projection
(:func:`ptzcal.geometry.aim.rays_from_pixels`, :func:`~ptzcal.geometry.aim.pixels_from_rays`).

Example
-------
>>> import numpy as np
>>> from ptzcal.geometry.camera import Intrinsics
>>> cam = Intrinsics(fx=1000, fy=1000, ox=639.5, oy=359.5, image_width=1280, image_height=720)
>>> mount = Mount(position=[0, 0, 10], world_from_base=mount_rotation(0, 0, 0))   # level, looking north
>>> pan, tilt = aim_at_world(mount, [[0, 10, 0]])         # a point 10 m north on the ground: 45 deg down
>>> float(np.degrees(pan[0])), float(np.degrees(tilt[0]))
(0.0, -45.0)
>>> np.round(ground_points(cam, mount, pan[0], tilt[0], [[639.5, 359.5]]).world, 9)
array([[ 0., 10.,  0.]])
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from ..errors import DegenerateDataError, InputError
from .aim import _camera, _distortion, _image_radius, in_image, pixels_from_rays, rays_from_pixels
from .head import as_head_errors, base_from_camera_of, head_rotation_derivatives, pose_from_direction
from .rotations import Rx, Rz, nearest_rotation
from .validate import as_finite, as_points, as_positive

#: base-to-world rotation of a level camera looking north (heading, elevation, roll 0): camera x east, y down,
#: z north (columns are the camera axes in world coordinates)
W0 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])

#: the order of the mount's six parameters (covariances, standard errors): metres, then radians
MOUNT_PARAMETERS = ("x", "y", "z", "heading", "elevation", "roll")

#: default maximum ground range of a footprint (metres): rays near the horizon are clipped there
DEFAULT_MAX_RANGE_M = 1000.0

#: pixels per image edge sampled for a footprint
DEFAULT_EDGE_SAMPLES = 64


def mount_rotation(heading, elevation, roll) -> np.ndarray:
    """``world_from_base = Rz(-heading) W0 Rx(elevation) Rz(roll)`` (radians; broadcast, (..., 3, 3)).

    ``heading``: compass bearing of the optical axis at pan 0, tilt 0 (0 north = +y, pi/2 east = +x);
    ``elevation``: its angle above the horizontal (positive up); ``roll``: about the optical axis, positive
    turning the camera's x axis towards its y axis.

    >>> import numpy as np
    >>> np.round(mount_rotation(np.pi / 2, 0, 0) @ [0, 0, 1], 12)   # heading 90: looks east
    array([1., 0., 0.])
    """
    return Rz(-np.asarray(heading, dtype=np.float64)) @ W0 @ Rx(elevation) @ Rz(roll)


def mount_angles(world_from_base) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(heading, elevation, roll) radians of base-to-world rotation(s) (..., 3, 3); inverse of :func:`mount_rotation`.

    ``d = world_from_base [0, 0, 1]``: ``heading = atan2(d_x, d_y)`` in (-pi, pi], ``elevation = atan2(d_z,
    hypot(d_x, d_y))``, and ``Rz(roll) = (Rz(-heading) W0 Rx(elevation))^T world_from_base``. Looking straight
    up or down the heading is read from the camera's y axis (roll 0), as ``decompose`` does.
    """
    R = as_finite(world_from_base, "world_from_base")
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise InputError(f"world_from_base must have shape (..., 3, 3), got {tuple(R.shape)}")
    d = R[..., :, 2]
    horiz = np.hypot(d[..., 0], d[..., 1])
    elevation = np.arctan2(d[..., 2], horiz)
    vertical = horiz < 1e-12
    y = R[..., :, 1] * np.where(d[..., 2] > 0, 1.0, -1.0)[..., None]  # camera y: towards -heading when looking up
    heading = np.where(vertical, np.arctan2(y[..., 0], y[..., 1]), np.arctan2(d[..., 0], d[..., 1]))
    M = np.swapaxes(mount_rotation(heading, elevation, 0.0), -1, -2) @ R
    roll = np.where(vertical, 0.0, np.arctan2(M[..., 1, 0], M[..., 0, 0]))
    heading = np.where(heading == -np.pi, np.pi, heading)
    return heading, elevation, roll


@dataclass(frozen=True)
class Mount:
    """A mounted head: camera centre ``position`` (3,) in world metres and ``world_from_base`` (3, 3).

    ``covariance`` (6, 6), optional: of (x, y, z) in metres and a small rotation ``delta`` (radians) applied as
    ``world_from_base exp([delta]x)`` (the base's own axes), as :func:`ptzcal.geometry.mount_fit.fit_mount`
    returns it. ``rms_px``: the registration's reprojection RMS. ``origin``: (latitude_deg, longitude_deg,
    height_m) of the world origin (WGS 84) when the world is a local east-north-up frame, else None.
    ``head_errors``: the head's (tilt-axis error, base roll) in radians (:mod:`ptzcal.geometry.head`); a model
    file keeps them in ``selfcal.head_errors`` (not in its ``mount`` block), and ``ptzcal.world`` attaches them.
    ``head_error_jacobian`` (6, 2), optional: how the registration would have moved the mount's parameters (the
    parametrization of ``covariance``) per radian of each head error (``fit_mount(..., head_error_sensitivity=
    True)``), so that the head errors' own standard errors reach aims and ground points through the mount too.
    """

    position: np.ndarray
    world_from_base: np.ndarray
    covariance: np.ndarray | None = None
    rms_px: float | None = None
    origin: tuple[float, float, float] | None = None
    extra: dict = field(default_factory=dict)
    head_errors: tuple[float, float] = (0.0, 0.0)
    head_error_jacobian: np.ndarray | None = None

    def __post_init__(self):
        pos = as_finite(self.position, "mount position").astype(np.float64)
        if pos.shape != (3,):
            raise InputError(f"mount position must be [x, y, z] (metres), got shape {pos.shape}")
        R = as_finite(self.world_from_base, "mount world_from_base")
        if R.shape != (3, 3):
            raise InputError(f"mount world_from_base must be 3x3, got shape {R.shape}")
        if not (np.abs(R.T @ R - np.eye(3)).max() < 1e-6 and np.linalg.det(R) > 0):
            raise InputError("mount world_from_base must be a proper rotation (orthonormal, determinant +1)")
        object.__setattr__(self, "position", pos)
        object.__setattr__(self, "world_from_base", nearest_rotation(R))
        object.__setattr__(self, "head_errors", as_head_errors(self.head_errors, "mount head errors"))
        if self.head_error_jacobian is not None:
            J = as_finite(self.head_error_jacobian, "mount head_error_jacobian")
            if J.shape != (6, 2):
                raise InputError(f"mount head_error_jacobian must be 6x2, got shape {J.shape}")
            object.__setattr__(self, "head_error_jacobian", J)
        if self.covariance is not None:
            cov = as_finite(self.covariance, "mount covariance")
            if cov.shape != (6, 6) or not np.allclose(cov, cov.T, rtol=1e-9, atol=0) or \
                    np.linalg.eigvalsh(0.5 * (cov + cov.T)).min() < -1e-12 * max(1.0, np.abs(cov).max()):
                raise InputError("mount covariance must be a symmetric positive semi-definite 6x6 matrix")
            object.__setattr__(self, "covariance", 0.5 * (cov + cov.T))

    @classmethod
    def from_angles(cls, position, heading, elevation, roll, **kw) -> Mount:
        """A mount from its centre and heading, elevation, roll (radians)."""
        return cls(position=position, world_from_base=mount_rotation(heading, elevation, roll), **kw)

    @property
    def angles(self) -> tuple[float, float, float]:
        """(heading, elevation, roll) in radians."""
        h, e, r = mount_angles(self.world_from_base)
        return float(h), float(e), float(r)

    def perturbed(self, p) -> Mount:
        """The mount moved by parameters ``p`` (6,) = (dx, dy, dz, delta): ``position + dx``,
        ``world_from_base exp([delta]x)`` (the parametrization of ``covariance``)."""
        from .rotations import rotation_from_rotvec

        p = np.asarray(p, dtype=np.float64)
        return Mount(position=self.position + p[:3], world_from_base=self.world_from_base @ rotation_from_rotvec(p[3:]),
                     origin=self.origin, head_errors=self.head_errors)

    def with_head_errors(self, head_errors) -> Mount:
        """The same mount (the same numbers, not renormalized) on a head with ``head_errors`` = (tilt-axis error,
        base roll) radians."""
        out = copy.copy(self)
        object.__setattr__(out, "head_errors", as_head_errors(head_errors, "mount head errors"))
        return out


def mount_with_head_error_step(mount: Mount, index: int, step: float) -> Mount:
    """The mount on a head whose error ``index`` (0 the tilt-axis error, 1 the base roll) is moved by ``step``
    radians, and, when the mount has a ``head_error_jacobian``, moved as its registration would have moved with
    that head (``perturbed(step J[:, index])``): the derivative of anything computed through it is then the total
    one (the head error directly, and through the registration that held it fixed)."""
    errors = list(mount.head_errors)
    errors[index] += step
    moved = mount if mount.head_error_jacobian is None else mount.perturbed(step * mount.head_error_jacobian[:, index])
    return moved.with_head_errors(errors)


def world_from_camera(mount: Mount, pan, tilt) -> np.ndarray:
    """``world_from_base B(pan, tilt; δ, ρ)`` with the mount's head errors (radians; pan and tilt broadcast):
    (..., 3, 3)."""
    return mount.world_from_base @ base_from_camera_of(pan, tilt, mount.head_errors)


def _world_points(X, name: str = "world points") -> np.ndarray:
    return as_points(X, 3, name)


def camera_points(mount: Mount, pan, tilt, X) -> np.ndarray:
    """Camera-frame coordinates (N, 3) of world points X (N, 3) at head pose(s) pan, tilt (scalars or (N,))."""
    X = _world_points(X)
    R = world_from_camera(mount, pan, tilt)
    return np.einsum("...ji,...j->...i", R, X - mount.position)


@dataclass(frozen=True)
class Projection:
    """World points seen at a head pose: ``pixels`` (N, 2) (NaN behind the camera), ``depth`` (N,) metres along
    the optical axis, ``in_view`` (N,) bool (on the image, in front, within the undistorted image radius) or
    None without an image size."""

    pixels: np.ndarray
    depth: np.ndarray
    in_view: np.ndarray | None


def project(intrinsics, mount: Mount, pan, tilt, X) -> Projection:
    """Pixels of world points X (N, 3) at head pose (pan, tilt): ``K distort(X_cam / z)``.

    >>> import numpy as np
    >>> from ptzcal.geometry.camera import Intrinsics
    >>> cam = Intrinsics(fx=1000, fy=1000, ox=640, oy=360)
    >>> m = Mount.from_angles([0, 0, 0], 0, 0, 0)
    >>> np.round(project(cam, m, 0, 0, [[1, 10, 0]]).pixels, 6)   # 1 m east of a point 10 m north: right
    array([[740., 360.]])
    """
    cam = _camera(intrinsics)
    xc = camera_points(mount, pan, tilt, X)
    depth = xc[:, 2]
    front = depth > 0
    uv = np.full((len(xc), 2), np.nan)
    if front.any():
        uv[front] = pixels_from_rays(cam, xc[front])
    in_view = None
    if cam.image_size is not None:
        in_view = in_image(uv, cam.image_size) & front
        if _distortion(cam) is not None and front.any():
            with np.errstate(divide="ignore", invalid="ignore"):
                radius = np.hypot(xc[:, 0], xc[:, 1]) / depth
            in_view &= radius <= _image_radius(cam, cam.image_size) * (1 + 1e-9)
    return Projection(pixels=uv, depth=depth, in_view=in_view)


def pixel_rays_world(intrinsics, mount: Mount, pan, tilt, pixels) -> np.ndarray:
    """World-frame rays (N, 3) of pixels (N, 2) (undistorted; not normalized: camera z = 1)."""
    d_cam = rays_from_pixels(intrinsics, pixels)
    R = world_from_camera(mount, pan, tilt)
    return np.einsum("...ij,...j->...i", R, d_cam)


@dataclass(frozen=True)
class GroundHit:
    """Where rays meet the plane z = H: ``world`` (N, 3) (NaN where they do not), ``range_m`` (N,) from the camera
    centre, ``ground_range_m`` (N,) horizontal distance from the camera's foot, ``hits`` (N,) bool."""

    world: np.ndarray
    range_m: np.ndarray
    ground_range_m: np.ndarray
    hits: np.ndarray


def intersect_ground(mount: Mount, rays_world, ground_z: float = 0.0) -> GroundHit:
    """``position + t d`` with ``t = (H - position_z) / d_z`` for world rays d (N, 3); a hit needs t > 0 (finite).

    No error for misses: ``hits`` is False there and the points are NaN (see :func:`ground_points`).
    """
    d = as_finite(rays_world, "rays")
    H = float(as_finite(ground_z, "ground z"))
    C = mount.position
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = (H - C[2]) / d[:, 2]
        hits = np.isfinite(t) & (t > 0)
        P = C + np.where(hits, t, np.nan)[:, None] * d
        ground = np.hypot(P[:, 0] - C[0], P[:, 1] - C[1])
        rng = np.linalg.norm(P - C, axis=1)
    return GroundHit(world=P, range_m=rng, ground_range_m=ground, hits=hits & np.isfinite(rng))


def ray_elevation(rays_world) -> np.ndarray:
    """Elevation (radians) of world rays (N, 3) above the horizontal plane."""
    d = np.asarray(rays_world, dtype=np.float64)
    return np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1]))


def ground_points(intrinsics, mount: Mount, pan, tilt, pixels, ground_z: float = 0.0) -> GroundHit:
    """Where pixels (N, 2) seen at head pose (pan, tilt) meet the plane z = ``ground_z`` (metres).

    Raises InputError naming the first pixel whose ray does not meet the plane in front of the camera (at or
    above the horizon for a camera above the plane), with the ray's elevation.
    """
    px = as_points(pixels, 2, "pixels")
    rays = pixel_rays_world(intrinsics, mount, pan, tilt, px)
    hit = intersect_ground(mount, rays, ground_z)
    if not hit.hits.all():
        i = int(np.flatnonzero(~hit.hits)[0])
        el = float(np.degrees(ray_elevation(rays[i:i + 1])[0]))
        above = mount.position[2] > ground_z
        where = "above the horizon" if above and el >= 0 else "away from the plane"
        raise InputError(f"pixel ({px[i, 0]:g}, {px[i, 1]:g}) looks {where}: its ray has elevation {el:.4f} deg and "
                         f"never meets the plane z = {ground_z:g} m in front of the camera (centre at z = "
                         f"{mount.position[2]:g} m)" + (f"; {int((~hit.hits).sum())} of {len(px)} pixels" if
                                                        len(px) > 1 else ""))
    return hit


def aim_at_world(mount: Mount, X) -> tuple[np.ndarray, np.ndarray]:
    """Head pose(s) (pan, tilt) in radians, arrays (N,), that put world points X (N, 3) on the principal point.

    ``d = world_from_base^T (X - position) / |X - position|``; the ideal head: ``pan = atan2(d_x, d_z)``,
    ``tilt = asin(-d_y)`` (as ``atan2(-d_y, hypot(d_x, d_z))``), exact since ``B(pan, tilt)^T d = [0, 0, 1]``.
    With the mount's head errors the closed-form inverse :func:`ptzcal.geometry.head.pose_from_direction`
    (``B(pan, tilt; δ, ρ) [0, 0, 1] = d``: the point lands on the real head's optical axis). Pan in (-pi, pi].
    A point at the camera centre has no direction (DegenerateDataError).
    """
    X = _world_points(X)
    q = (X - mount.position) @ mount.world_from_base  # world_from_base^T (X - C), row-wise
    n = np.linalg.norm(q, axis=1)
    if not (n > 0).all():
        i = int(np.flatnonzero(~(n > 0))[0])
        raise DegenerateDataError(f"world point {i} is at the camera centre: it has no direction")
    if mount.head_errors[0]:
        return pose_from_direction(q, mount.head_errors[0])
    pan = np.arctan2(q[:, 0], q[:, 2])
    tilt = np.arctan2(-q[:, 1], np.hypot(q[:, 0], q[:, 2]))
    pan = np.where(pan == -np.pi, np.pi, pan)
    return pan, tilt


#: central-difference steps of the mount's parameters (metres, then radians) for first-order propagation
MOUNT_STEPS = np.array([1e-6] * 3 + [1e-8] * 3)


def aim_standard_errors(mount: Mount, X, head_error_se=(0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """First-order standard errors (radians, (N,) each) of the pose :func:`aim_at_world` gives for world points
    X (N, 3), from the mount's ``covariance`` (6, 6; none: no term) and the standard errors (radians) of the head's
    errors (tilt-axis error, base roll), taken as independent of the mount's noise: ``J Sigma J^T`` with J by
    central differences (:data:`MOUNT_STEPS`; 1e-3 SE of a head error, :func:`mount_with_head_error_step`, so
    through the registration when the mount has a ``head_error_jacobian``; without one the base roll does not
    move the optical axis and the tilt-axis error counts alone, an upper bound). Pan differences wrapped.
    """
    X = _world_points(X)

    def diff(m_plus, m_minus):
        (p1, t1), (p2, t2) = aim_at_world(m_plus, X), aim_at_world(m_minus, X)
        return np.column_stack([np.angle(np.exp(1j * (p1 - p2))), t1 - t2])

    var = np.zeros((len(X), 2))
    if mount.covariance is not None:
        J = np.empty((len(X), 2, 6))
        for k in range(6):  # the mount's six parameters
            p = np.zeros(6)
            p[k] = MOUNT_STEPS[k]
            J[:, :, k] = diff(mount.perturbed(p), mount.perturbed(-p)) / (2 * MOUNT_STEPS[k])
        var += np.einsum("nik,kl,nil->ni", J, mount.covariance, J)
    for j in head_error_sensitivities(mount, head_error_se, diff):
        var += j ** 2
    return np.sqrt(var[:, 0]), np.sqrt(var[:, 1])


def head_error_sensitivities(mount: Mount, head_error_se, difference) -> list[np.ndarray]:
    """How a quantity computed through ``mount`` moves per standard error of each head error (tilt-axis error,
    base roll) that has one: a list of arrays, ``difference(up, down) / (2 h) x se`` with ``up``, ``down`` the
    mount on a head whose error is moved by ``h = +-1e-3 se`` (:func:`mount_with_head_error_step`, so through the
    registration when the mount has a ``head_error_jacobian``) and ``difference`` the quantity's difference between
    them (wrapped for angles). The one home of the head errors' first-order propagation (``aim_standard_errors``,
    ``ptzcal.world``'s ground covariance)."""
    out = []
    for i, se in enumerate(head_error_se):  # the tilt-axis error, the base roll
        if se:
            h = 1e-3 * se
            out.append(difference(mount_with_head_error_step(mount, i, h), mount_with_head_error_step(mount, i, -h))
                       / (2 * h) * se)
    return out


def distance_from_camera(mount: Mount, X) -> np.ndarray:
    """Distances (N,) metres from the camera centre to world points X (N, 3)."""
    return np.linalg.norm(_world_points(X) - mount.position, axis=1)


# ---------------------------------------------------------------------------------------------- image Jacobian

@dataclass(frozen=True)
class ImageJacobian:
    """Derivatives of the pixel of world points: ``d_world`` (N, 2, 3) px/m, ``d_pan`` and ``d_tilt`` (N, 2) px/rad.

    Pixel velocity: ``du/dt = d_world @ dX/dt + d_pan * pan_rate + d_tilt * tilt_rate`` (:meth:`velocity`).
    """

    d_world: np.ndarray
    d_pan: np.ndarray
    d_tilt: np.ndarray

    def velocity(self, world_velocity=None, pan_rate=0.0, tilt_rate=0.0) -> np.ndarray:
        """Pixel velocities (N, 2) in px/s from world velocities (N, 3) m/s and head rates (rad/s)."""
        v = np.zeros(self.d_world.shape[:1] + (3,)) if world_velocity is None else as_finite(world_velocity,
                                                                                             "world velocity")
        pr = np.asarray(pan_rate, dtype=np.float64)[..., None]
        tr = np.asarray(tilt_rate, dtype=np.float64)[..., None]
        return np.einsum("nij,nj->ni", self.d_world, np.broadcast_to(v, self.d_world.shape[:1] + (3,))) + \
            self.d_pan * pr + self.d_tilt * tr


def _pixel_from_camera_jacobian(cam, xc: np.ndarray) -> np.ndarray:
    """d pixel / d X_cam (N, 2, 3) at camera points xc (N, 3), z > 0, through OpenCV's distortion model.

    ``cv2.projectPoints`` with identity K returns d(distorted normalized point)/d(tvec), which is the derivative
    with respect to X_cam; then the pixel is ``[[fx, skew], [0, fy]]`` times it.
    """
    dist = _distortion(cam)
    if dist is None:
        x, y, z = xc[:, 0], xc[:, 1], xc[:, 2]
        dn = np.zeros((len(xc), 2, 3))
        dn[:, 0, 0] = 1 / z
        dn[:, 0, 2] = -x / z ** 2
        dn[:, 1, 1] = 1 / z
        dn[:, 1, 2] = -y / z ** 2
    else:
        import cv2

        _, jac = cv2.projectPoints(xc.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), np.eye(3), dist)
        dn = jac[:, 3:6].reshape(len(xc), 2, 3)
    A = np.array([[cam.fx, cam.skew], [0.0, cam.fy]])
    return np.einsum("ij,njk->nik", A, dn)


def image_jacobian(intrinsics, mount: Mount, pan, tilt, X) -> ImageJacobian:
    """The image Jacobian of world points X (N, 3) at head pose (pan, tilt) (scalars or (N,)), in front.

    With ``q = world_from_base^T (X - C)`` and ``X_cam = B(pan, tilt; δ, ρ)^T q`` (the mount's head errors):
    ``dX_cam/dX = world_from_camera^T``, ``dX_cam/dpan = (dB/dpan)^T q``, ``dX_cam/dtilt = (dB/dtilt)^T q``
    (:func:`ptzcal.geometry.head.head_rotation_derivatives`, exact), chained with the projection's derivative
    (distortion included). Checked against central differences of :func:`project` in the tests.
    """
    cam = _camera(intrinsics)
    X = _world_points(X)
    pan_a, tilt_a = np.broadcast_arrays(as_finite(pan, "pan"), as_finite(tilt, "tilt"))
    R_cw = np.swapaxes(world_from_camera(mount, pan_a, tilt_a), -1, -2)
    xc = camera_points(mount, pan_a, tilt_a, X)
    if not (xc[:, 2] > 0).all():
        i = int(np.flatnonzero(~(xc[:, 2] > 0))[0])
        raise InputError(f"world point {i} is behind the camera: it has no pixel")
    q = (X - mount.position) @ mount.world_from_base
    pan_n, tilt_n = (np.broadcast_to(a, (len(X),)) for a in (pan_a, tilt_a))
    _, dB = head_rotation_derivatives(pan_n, tilt_n, *mount.head_errors)
    dxc_dpan = np.einsum("nji,nj->ni", dB[:, 0], q)
    dxc_dtilt = np.einsum("nji,nj->ni", dB[:, 1], q)
    J = _pixel_from_camera_jacobian(cam, xc)
    return ImageJacobian(d_world=J @ R_cw,
                         d_pan=np.einsum("nij,nj->ni", J, dxc_dpan), d_tilt=np.einsum("nij,nj->ni", J, dxc_dtilt))


# -------------------------------------------------------------------------------------------------- footprint

def image_border(image_size, samples_per_edge: int = DEFAULT_EDGE_SAMPLES) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (4 n, 2) along the image border (the outer edge of the pixels: -0.5 .. W - 0.5), clockwise in the
    image from the top-left corner, and their perimeter parameter s in [0, 4) (edge index + fraction)."""
    w, h = image_size
    s = np.arange(4 * samples_per_edge) / samples_per_edge
    return border_pixels(s, image_size), s


def border_pixels(s, image_size) -> np.ndarray:
    """Pixels of perimeter parameters s (any shape, wrapped to [0, 4)): edge 0 top (left to right), 1 right
    (down), 2 bottom (right to left), 3 left (up)."""
    w, h = image_size
    s = np.mod(np.asarray(s, dtype=np.float64), 4.0)
    edge = np.minimum(np.floor(s).astype(int), 3)
    f = s - edge
    x0, x1, y0, y1 = -0.5, w - 0.5, -0.5, h - 0.5
    u = np.choose(edge, [x0 + f * (x1 - x0), np.full_like(f, x1), x1 - f * (x1 - x0), np.full_like(f, x0)])
    v = np.choose(edge, [np.full_like(f, y0), y0 + f * (y1 - y0), np.full_like(f, y1), y1 - f * (y1 - y0)])
    return np.stack([u, v], axis=-1)


@dataclass(frozen=True)
class Footprint:
    """The ground polygon an image covers: ``vertices`` (M, 3) world metres, counter-clockwise seen from above,
    not closed; ``on_border`` (M,) True for vertices that are rays of the image border, False for vertices on the
    arc at ``max_range_m``; ``clipped``: the border passed beyond the range (or the horizon) somewhere."""

    vertices: np.ndarray
    on_border: np.ndarray
    clipped: bool
    max_range_m: float
    ground_z: float

    @property
    def area_m2(self) -> float:
        x, y = self.vertices[:, 0], self.vertices[:, 1]
        return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _border_ground(cam, mount, pan, tilt, s, size, ground_z, max_range):
    """(ground points (n, 3), ok (n,), ground range (n,)) of border parameters s; ok: hits within max_range."""
    rays = pixel_rays_world(cam, mount, pan, tilt, border_pixels(s, size))
    hit = intersect_ground(mount, rays, ground_z)
    rng = np.where(hit.hits, hit.ground_range_m, np.inf)
    return hit.world, rng <= max_range, rng


def _crossings(cam, mount, pan, tilt, s_in, s_out, size, ground_z, max_range, iterations: int = 60):
    """Border parameters between s_in (inside the range) and s_out (outside) where the ground range is max_range:
    bisection, vectorized over the crossings (the range grows to infinity towards the horizon, so it is crossed)."""
    lo, hi = np.array(s_in, dtype=np.float64), np.array(s_out, dtype=np.float64)
    for _ in range(iterations):  # bisection steps, each over all crossings at once
        mid = 0.5 * (lo + hi)
        _, ok, _ = _border_ground(cam, mount, pan, tilt, mid, size, ground_z, max_range)
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    return lo


def _arc(mount, ground_z, a0, a1, max_range, step=0.5 * np.pi / 180) -> np.ndarray:
    """Points (k, 3) strictly between azimuths a0 and a1 (mathematical angles, going counter-clockwise by a1 - a0
    in (-2 pi, 2 pi)) on the circle of radius max_range about the camera's foot."""
    n = max(int(np.ceil(abs(a1 - a0) / step)), 1)
    a = a0 + (a1 - a0) * np.arange(1, n) / n
    C = mount.position
    return np.column_stack([C[0] + max_range * np.cos(a), C[1] + max_range * np.sin(a), np.full(a.shape, ground_z)])


def _arc_direction(cam, mount, pan, tilt, ground_z, a0, a1, max_range) -> float:
    """The signed sweep from azimuth a0 to a1 whose middle is in view (the arc inside the image)."""
    d = np.mod(a1 - a0, 2 * np.pi)  # counter-clockwise sweep in [0, 2 pi)
    C = mount.position
    sweeps = np.array([d, d - 2 * np.pi])
    mids = a0 + 0.5 * sweeps
    pts = np.column_stack([C[0] + max_range * np.cos(mids), C[1] + max_range * np.sin(mids), [ground_z] * 2])
    seen = project(cam, mount, pan, tilt, pts).in_view
    if seen[0] != seen[1]:
        return float(sweeps[0] if seen[0] else sweeps[1])
    return float(sweeps[np.argmin(np.abs(sweeps))])


def footprint(intrinsics, mount: Mount, pan: float, tilt: float, ground_z: float = 0.0,
              max_range: float = DEFAULT_MAX_RANGE_M, samples_per_edge: int = DEFAULT_EDGE_SAMPLES) -> Footprint:
    """The polygon of the plane z = ``ground_z`` the image covers at head pose (pan, tilt), within ``max_range``
    metres (horizontal, from the camera's foot).

    The border is sampled ``samples_per_edge`` times per edge (distortion bends it); samples whose rays meet the
    plane within the range are vertices; where the border leaves the range (or rises above the horizon) the exact
    crossing is found by bisection along the border and the polygon follows the circle of radius ``max_range``
    (the part inside the image) to where the border comes back. Needs the image size. Raises InputError when no
    part of the plane within the range is in view.
    """
    cam = _camera(intrinsics)
    if cam.image_size is None:
        raise InputError("a footprint needs the image size (image_width, image_height in the camera file)")
    max_range = as_positive(max_range, "max range", "metres")
    size = cam.image_size
    _, s = image_border(size, int(samples_per_edge))
    P, ok, _ = _border_ground(cam, mount, pan, tilt, s, size, ground_z, max_range)
    if ok.all():
        return _oriented(P, np.ones(len(P), bool), False, max_range, ground_z)
    if not ok.any():
        return _no_border_footprint(cam, mount, pan, tilt, ground_z, max_range)
    nxt = np.roll(ok, -1)
    exits = np.flatnonzero(ok & ~nxt)  # ok at i, not at i + 1
    entries = np.flatnonzero(~ok & nxt)  # not ok at i, ok at i + 1
    n = len(s)
    s_exit = _crossings(cam, mount, pan, tilt, s[exits], s[exits] + 1.0 / samples_per_edge, size, ground_z, max_range)
    s_entry = _crossings(cam, mount, pan, tilt, s[(entries + 1) % n] + np.where(entries + 1 == n, 4.0, 0.0),
                         s[entries] + 0.0, size, ground_z, max_range)
    Pe, _, _ = _border_ground(cam, mount, pan, tilt, s_exit, size, ground_z, max_range)
    Pn, _, _ = _border_ground(cam, mount, pan, tilt, s_entry, size, ground_z, max_range)
    return _assemble(cam, mount, pan, tilt, ground_z, max_range, P, ok, exits, entries, Pe, Pn)


def _assemble(cam, mount, pan, tilt, ground_z, max_range, P, ok, exits, entries, Pe, Pn) -> Footprint:
    """Walk the border from the first entry: inside samples, the exit crossing, the arc, the next entry crossing."""
    n = len(P)
    C = mount.position
    order = np.argsort(entries)
    entries, Pn = entries[order], Pn[order]
    pieces, flags = [], []
    for k, e in enumerate(entries):  # one piece per stretch of the border inside the range (a few)
        start = (e + 1) % n
        stop = exits[np.argmin(np.mod(exits - start, n))]
        idx = np.mod(np.arange(start, start + np.mod(stop - start, n) + 1), n)
        j = int(np.flatnonzero(exits == stop)[0])
        a0 = np.arctan2(Pe[j, 1] - C[1], Pe[j, 0] - C[0])
        nxt = Pn[(k + 1) % len(entries)]
        a1 = np.arctan2(nxt[1] - C[1], nxt[0] - C[0])
        arc = _arc(mount, ground_z, a0, a0 + _arc_direction(cam, mount, pan, tilt, ground_z, a0, a1, max_range),
                   max_range)
        pieces += [Pn[k:k + 1], P[idx], Pe[j:j + 1], arc]
        flags += [np.ones(1, bool), np.ones(len(idx), bool), np.ones(1, bool), np.zeros(len(arc), bool)]
    return _oriented(np.vstack(pieces), np.concatenate(flags), True, max_range, ground_z)


def _no_border_footprint(cam, mount, pan, tilt, ground_z, max_range) -> Footprint:
    """No border ray meets the plane within the range: the whole circle when it is in view, else an error."""
    C = mount.position
    a = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    circle = np.column_stack([C[0] + max_range * np.cos(a), C[1] + max_range * np.sin(a), np.full(a.shape, ground_z)])
    if project(cam, mount, pan, tilt, circle).in_view.all():
        return _oriented(circle, np.zeros(len(a), bool), True, max_range, ground_z)
    raise InputError(f"the image sees no part of the plane z = {ground_z:g} m within {max_range:g} m of the camera "
                     "(the whole border looks above the horizon or beyond the range): tilt down, or raise --max-range")


def _oriented(P, on_border, clipped, max_range, ground_z) -> Footprint:
    x, y = P[:, 0], P[:, 1]
    signed = 0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    if signed < 0:
        P, on_border = P[::-1], on_border[::-1]
    return Footprint(vertices=np.ascontiguousarray(P), on_border=np.ascontiguousarray(on_border), clipped=clipped,
                     max_range_m=float(max_range), ground_z=float(ground_z))
