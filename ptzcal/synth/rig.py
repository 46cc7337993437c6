"""A reproducible non-planar calibration rig seen by a known camera (``ptzcal synth rig``).

The rig is the inside corner of a box: points spread uniformly over three mutually perpendicular
faces ``X = 0``, ``Y = 0``, ``Z = 0`` (each ``[0, 1]^2`` in world units, world up = +Z), seen by a camera
placed on the positive-octant side and looking at the box centre, with a random azimuth, elevation,
small roll and principal-point offset. ``P = K [R | T]`` with ``X_cam = R X + T`` (OpenCV frame).

Example
-------
>>> rig = make_rig(0, n_points=60, noise_px=0.5)
>>> rig.world.shape, rig.image.shape
((60, 3), (60, 2))
>>> bool(((rig.world @ rig.R.T + rig.T)[:, 2] > 0).all())  # every point in front of the camera
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..geometry.limits import MAX_PIXEL_PX
from ..geometry.rotations import Rz
from ..geometry.validate import as_count, as_finite, as_image_size, as_rng

#: at most this many rig points (memory: the candidates are 4x as many)
MAX_POINTS = 10 ** 7


@dataclass
class Rig:
    """A synthetic data set: world (N, 3), noisy pixels image (N, 2), noise-free image_clean (N, 2),
    the true camera K (3, 3), R, T, P (3, 4, scaled so ||P[2, :3]|| = 1), the outlier mask (N,)."""

    world: np.ndarray
    image: np.ndarray
    image_clean: np.ndarray
    K: np.ndarray
    R: np.ndarray
    T: np.ndarray
    P: np.ndarray
    outliers: np.ndarray
    noise_px: float
    image_size: tuple[int, int]

    @property
    def camera_center(self) -> np.ndarray:
        """C = -R^T T (world units)."""
        return -self.R.T @ self.T

    def truth(self) -> dict:
        """The truth file mapping (K, R, T, camera_matrix, camera_center, intrinsics, noise, outliers)."""
        K = self.K
        return {
            "intrinsics": {"fx": K[0, 0], "fy": K[1, 1], "ox": K[0, 2], "oy": K[1, 2], "skew": K[0, 1]},
            "image_width": self.image_size[0],
            "image_height": self.image_size[1],
            "K": K,
            "R": self.R,
            "T": self.T,
            "camera_matrix": self.P,
            "camera_center": self.camera_center,
            "noise_px": self.noise_px,
            "points": int(self.world.shape[0]),
            "outlier_indices": np.flatnonzero(self.outliers),
        }


def look_at(center, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """World-to-camera rotation (OpenCV frame) of a camera at ``center`` looking at ``target`` with
    its x axis horizontal: rows ``x = z ^ up`` (right), ``y = z ^ x`` (down), ``z`` (forward).

    InputError when the target is the centre or the view is along ``up`` (no horizontal x axis).

    >>> look_at([0, -5, 0], [0, 0, 0]).tolist()  # looking along +Y with up +Z: x = +X, y = -Z
    [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    """
    up = as_finite(up, "up")
    z = as_finite(target, "target") - as_finite(center, "centre")
    if z.shape != (3,) or up.shape != (3,):
        raise InputError(f"look_at needs 3-vectors, got centre {np.shape(center)}, target {np.shape(target)}, "
                         f"up {np.shape(up)}")
    dist = np.linalg.norm(z)
    if not (np.isfinite(dist) and dist > 0):
        raise InputError(f"look_at needs a target away from the camera centre, got {center} -> {target}")
    z /= dist
    x = np.cross(z, np.asarray(up, float))
    norm = np.linalg.norm(x)
    if not norm > 1e-12 * np.linalg.norm(up):
        raise InputError(f"look_at: the view direction {z.tolist()} is along up {list(up)}: no horizontal x axis")
    x /= norm
    return np.vstack([x, np.cross(z, x), z]) + 0.0


def _not_scalar(name: str, v):
    raise InputError(f"{name} must be one number, got {v!r}")


def point_count(n_points, most: int) -> int:
    """``n_points`` as a positive integer of at most ``most`` (a synthetic data set's size); InputError otherwise."""
    try:
        n = as_count(n_points, "number of points")
    except InputError:
        raise InputError(f"number of points must be a positive integer, got {n_points!r}") from None
    if n > most:
        raise InputError(f"number of points must be at most {most:g}, got {n}")
    return n


def make_rig(rng_or_seed=0, n_points: int = 60, noise_px: float = 0.5, outlier_fraction: float = 0.0, *,
             focal_px: float = 1000.0, image_size: tuple[int, int] = (1280, 960), skew: float = 0.0,
             aspect: float = 1.0, a34_zero: bool = False) -> Rig:
    """Make a rig data set (see the module docstring).

    ``noise_px``: standard deviation of Gaussian pixel noise; ``outlier_fraction``: the fraction of
    points whose pixel is replaced by a uniform random pixel at least 20 px from the truth;
    ``focal_px`` = fx, ``aspect`` = fy / fx, ``skew`` in px; ``a34_zero`` moves the world origin onto the
    camera's principal plane (Tz = 0, so a34 = 0: the case where the pinv DLT fails).
    """
    rng = as_rng(rng_or_seed)
    n_points = point_count(n_points, MAX_POINTS)
    noise_px, focal_px, aspect, skew, outlier_fraction = (
        float(as_finite(v, name)) if np.ndim(as_finite(v, name)) == 0 else
        _not_scalar(name, v) for v, name in ((noise_px, "noise"), (focal_px, "focal length"), (aspect, "aspect"),
                                             (skew, "skew"), (outlier_fraction, "outlier fraction")))
    if not (0.0 <= outlier_fraction < 1.0):
        raise InputError(f"outlier fraction must be in [0, 1), got {outlier_fraction}")
    if not (focal_px * aspect <= MAX_PIXEL_PX and focal_px <= MAX_PIXEL_PX and abs(skew) <= MAX_PIXEL_PX
            and noise_px <= MAX_PIXEL_PX):
        raise InputError(f"focal length, fy = aspect x focal, skew and noise must be at most {MAX_PIXEL_PX:g} px, "
                         f"got focal {focal_px:g}, aspect {aspect:g}, skew {skew:g}, noise {noise_px:g}")
    if not noise_px >= 0 or not focal_px > 0 or not aspect > 0:
        raise InputError(f"noise must be >= 0 and focal, aspect > 0, got noise {noise_px}, focal {focal_px}, "
                         f"aspect {aspect}")
    w, h = as_image_size(image_size)
    if w < 16 or h < 16:
        raise InputError(f"image size must be at least 16x16, got {w}x{h}")
    K = np.array([[focal_px, skew, (w - 1) / 2 + rng.uniform(-0.02, 0.02) * w],
                  [0.0, focal_px * aspect, (h - 1) / 2 + rng.uniform(-0.02, 0.02) * h],
                  [0.0, 0.0, 1.0]])
    # camera on the positive-octant side, looking at the box centre; the rig fills ~75% of the image
    az, el = np.radians(rng.uniform(25, 65)), np.radians(rng.uniform(25, 55))
    direction = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    dist = max(2.0, 1.6 * max(focal_px, focal_px * aspect) / (0.75 * min(w, h)))
    target = np.full(3, 0.5)
    C = target + dist * direction
    R = Rz(np.radians(rng.uniform(-10, 10))) @ look_at(C, target)
    T = -R @ C

    # candidates on the three faces, keep the first n_points that project inside the image
    m = 4 * int(n_points) + 30
    uv = rng.random((m, 2))
    face = rng.integers(0, 3, m)
    world = np.zeros((m, 3))
    world[face == 0] = np.column_stack([np.zeros(m), uv])[face == 0]  # X = 0
    world[face == 1] = np.column_stack([uv[:, 0], np.zeros(m), uv[:, 1]])[face == 1]  # Y = 0
    world[face == 2] = np.column_stack([uv, np.zeros(m)])[face == 2]  # Z = 0
    proj = (world @ R.T + T) @ K.T
    pix = proj[:, :2] / proj[:, 2:]
    inside = (proj[:, 2] > 0) & (pix[:, 0] >= 0) & (pix[:, 0] <= w - 1) & (pix[:, 1] >= 0) & (pix[:, 1] <= h - 1)
    keep = np.flatnonzero(inside)[: int(n_points)]
    if keep.size < n_points:
        raise InputError(f"only {keep.size} of {n_points} rig points fit in a {w}x{h} image at focal "
                         f"{focal_px} px: use a larger image or a shorter focal length")
    world, clean = world[keep], pix[keep]

    if a34_zero:
        # move the world origin to O = C + (camera x axis): a point on the principal plane, so Tz = 0
        O = C + R[0]
        world = world - O
        T = R @ O + T
        T[2] = 0.0

    image = clean + rng.normal(0.0, noise_px, clean.shape) if noise_px > 0 else clean.copy()
    outliers = np.zeros(int(n_points), dtype=bool)
    n_out = int(round(outlier_fraction * n_points))
    if n_out:
        idx = rng.choice(int(n_points), n_out, replace=False)
        outliers[idx] = True
        repl = rng.random((n_out, 2)) * [w - 1, h - 1]
        close = np.hypot(*(repl - clean[idx]).T) < 20
        while close.any():  # redraw the few that landed near their true pixel
            repl[close] = rng.random((int(close.sum()), 2)) * [w - 1, h - 1]
            close = np.hypot(*(repl - clean[idx]).T) < 20
        image[idx] = repl

    P = K @ np.hstack([R, T[:, None]])
    P = P / np.linalg.norm(P[2, :3])
    return Rig(world=world, image=image, image_clean=clean, K=K, R=R, T=T, P=P, outliers=outliers,
               noise_px=float(noise_px), image_size=(w, h))
