"""A multi-image PTZ sweep with known truth (``ptzcal synth sweep``).

A known PTZ camera (a :class:`ptzcal.model.PTZModel`: image size, pan/tilt device-unit mappings and a
zoom table) is commanded through a list of ``(device pan, device tilt, zoom)``. For every frame the
sweep records the commanded values, the true pan/tilt in degrees (``deg = offset + direction * scale *
device``, docs/conventions.md "Device units") and the true intrinsics (the zoom table evaluated at the
frame's zoom, PCHIP). Between consecutive frames it makes matched pixels of a pure rotation:
``x2 ~ K2 R12 K1^-1 x1`` with ``R12 = B(ψ2, τ2)^T B(ψ1, τ1)`` (:func:`ptzcal.geometry.rotations.relative_rotation`),
kept where the ray lies in front of camera 2 and inside its image, with Gaussian pixel noise on both
sides. Optionally it renders every frame from one photograph taken at pan = tilt = 0 by
``cv2.warpPerspective`` with ``H = K_i B_i^T K_photo^-1``.

Default camera (a typical 1080p PTZ dome): 0.01 degree per device unit on both axes, pan offset
2.5 degrees, tilt counting downwards (``direction = -1``), zoom 0..1 with the focal length growing
geometrically from 1400 to 4200 px and the principal point drifting 3 px over the range.

Example
-------
>>> s = make_sweep(0, n_frames=4, n_points=30)
>>> s.pan_deg.shape, len(s.pairs)
((4,), 3)
>>> p = s.pairs[0]
>>> p.pts1.shape == p.pts2.shape
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..geometry.camera import Intrinsics
from ..geometry.rotations import base_from_camera, relative_rotation
from ..geometry.validate import as_count, as_finite, as_rng
from ..model import PTZModel, UnitMapping, ZoomStep
from .rig import point_count

#: at most this many frames and matches per pair (memory)
MAX_FRAMES = 100_000
MAX_POINTS = 1_000_000


@dataclass
class SweepPair:
    """Matched pixels between frames ``first`` and ``second``: pts1 (M, 2) in the first image, pts2 in the second
    (noisy), their noise-free versions, and the true relative motion in degrees (``second`` minus ``first``)."""

    first: int
    second: int
    pts1: np.ndarray
    pts2: np.ndarray
    pts1_clean: np.ndarray
    pts2_clean: np.ndarray
    pan_deg: float
    tilt_deg: float
    first_tilt_deg: float


@dataclass
class Sweep:
    """A PTZ sweep: the true model, commanded device values (N,), true angles (N,) in degrees, the true
    intrinsics per frame (list of N :class:`Intrinsics`), the matched pairs of consecutive frames, and the
    pixel noise (px)."""

    model: PTZModel
    device_pan: np.ndarray
    device_tilt: np.ndarray
    zoom: np.ndarray
    pan_deg: np.ndarray
    tilt_deg: np.ndarray
    intrinsics: list[Intrinsics]
    pairs: list[SweepPair]
    noise_px: float

    @property
    def n_frames(self) -> int:
        return int(self.zoom.shape[0])

    def frame_truth(self) -> list[dict]:
        """One mapping per frame: commanded device values and zoom, true pan/tilt (deg) and intrinsics."""
        return [{"index": i, "device_pan": float(self.device_pan[i]), "device_tilt": float(self.device_tilt[i]),
                 "zoom": float(self.zoom[i]), "pan_deg": float(self.pan_deg[i]), "tilt_deg": float(self.tilt_deg[i]),
                 "intrinsics": self.intrinsics[i].as_dict()} for i in range(self.n_frames)]


def default_model(image_size: tuple[int, int] = (1920, 1080), focal_range_px: tuple[float, float] = (1400.0, 4200.0),
                  zoom_steps: int = 5) -> PTZModel:
    """The default sweep camera (see the module docstring)."""
    w, h = (int(v) for v in image_size)
    f0, f1 = (float(v) for v in focal_range_px)
    if not (0 < f0 <= f1) or zoom_steps < 1:
        raise InputError(f"focal range must be 0 < min <= max with >= 1 zoom step, got {focal_range_px}, {zoom_steps}")
    z = np.linspace(0.0, 1.0, int(zoom_steps)) if zoom_steps > 1 else np.zeros(1)
    f = f0 * (f1 / f0) ** z
    ox, oy = (w - 1) / 2 + 3.0 * z, (h - 1) / 2 - 2.0 * z  # a small optical-axis drift with zoom
    steps = tuple(ZoomStep(float(zi), float(fi), float(fi), float(xi), float(yi))
                  for zi, fi, xi, yi in zip(z, f, ox, oy, strict=True))
    return PTZModel(camera_name="synthetic-ptz", image_width=w, image_height=h, zoom_table=steps,
                    pan_units=UnitMapping(scale_deg_per_unit=0.01, offset_deg=2.5, direction=1,
                                          range=(-17000.0, 17000.0)),
                    tilt_units=UnitMapping(scale_deg_per_unit=0.01, offset_deg=0.0, direction=-1,
                                           range=(-2000.0, 9000.0)))


def commanded_raster(model: PTZModel, n_frames: int, pan_range_deg=(-20.0, 20.0), tilt_range_deg=(-10.0, -2.0),
                     zooms=(0.0,)) -> np.ndarray:
    """Commanded rows ``(device pan, device tilt, zoom)`` (n_frames, 3): pan stepping linearly across
    ``pan_range_deg`` and tilt across ``tilt_range_deg``, the frames split into consecutive blocks, one per
    zoom value in ``zooms``; device values rounded to whole units, as a head accepts them."""
    try:
        n = as_count(n_frames, "frames", 2)
    except InputError:
        raise InputError(f"a sweep needs at least 2 frames, got {n_frames!r}") from None
    if n > MAX_FRAMES:
        raise InputError(f"a sweep has at most {MAX_FRAMES} frames, got {n}")
    pan_range_deg, tilt_range_deg = as_finite(pan_range_deg, "pan range"), as_finite(tilt_range_deg, "tilt range")
    if pan_range_deg.shape != (2,) or tilt_range_deg.shape != (2,):
        raise InputError(f"pan and tilt ranges must be (min, max) in degrees, got {pan_range_deg.shape} and "
                         f"{tilt_range_deg.shape}")
    pan = np.linspace(*pan_range_deg, n)
    tilt = np.linspace(*tilt_range_deg, n)
    zooms = as_finite(zooms, "zooms").ravel()
    if zooms.size == 0:
        raise InputError("zooms must hold at least one zoom value")
    block = np.minimum((np.arange(n) * len(zooms)) // n, len(zooms) - 1)
    return np.column_stack([np.round(model.pan_units.device_from_deg(pan)),
                            np.round(model.tilt_units.device_from_deg(tilt)), zooms[block]])


def commanded_from_trajectory(model: PTZModel, pan_deg, tilt_deg, focal_px, n_frames: int | None = None) -> np.ndarray:
    """Commanded rows for a recorded trajectory (true pan, tilt in degrees and focal length in px per frame,
    e.g. ``../shared/data/ptz-basketball/seq1.txt``): device values from the unit mappings (not rounded, so the
    angles are the recorded ones) and the zoom whose focal length (model fx) equals the recorded focal length,
    by inverting the monotone zoom curve (clipped to the zoom table). ``n_frames`` picks evenly spaced frames."""
    pan_deg, tilt_deg, focal_px = (as_finite(a, name).ravel() for a, name in
                                   ((pan_deg, "pan"), (tilt_deg, "tilt"), (focal_px, "focal length")))
    if model.zoom_range is None:
        raise InputError("following a trajectory needs a model with a zoom table")
    if not (pan_deg.shape == tilt_deg.shape == focal_px.shape) or pan_deg.size < 2:
        raise InputError(f"a trajectory needs >= 2 frames of pan, tilt, focal; got {pan_deg.size}")
    if n_frames is not None and n_frames < pan_deg.size:
        idx = np.round(np.linspace(0, pan_deg.size - 1, int(n_frames))).astype(int)
        pan_deg, tilt_deg, focal_px = pan_deg[idx], tilt_deg[idx], focal_px[idx]
    lo, hi = model.zoom_range
    zs = np.linspace(lo, hi, 2001)
    fz = model.evaluate(zs)["fx"]
    if not np.all(np.diff(fz) > 0):
        raise InputError("the zoom table's focal length must increase with zoom to follow a trajectory")
    zoom = np.interp(focal_px, fz, zs)  # dense monotone inverse of the PCHIP curve
    return np.column_stack([model.pan_units.device_from_deg(pan_deg), model.tilt_units.device_from_deg(tilt_deg),
                            zoom])


def _pair(rng, i: int, k1: Intrinsics, k2: Intrinsics, pose1, pose2, n_points: int, noise_px: float) -> SweepPair:
    """Matched pixels of a pure rotation from pose1 to pose2 (radians), vectorized over the points."""
    w1, h1 = k1.image_size
    w2, h2 = k2.image_size
    H = k2.K @ relative_rotation(pose1[0], pose1[1], pose2[0], pose2[1]) @ k1.K_inv
    m = 20 * int(n_points) + 50  # oversample; the overlap of two frames may be small
    x1 = rng.random((m, 2)) * [w1 - 1, h1 - 1]
    p = np.column_stack([x1, np.ones(m)]) @ H.T
    with np.errstate(divide="ignore", invalid="ignore"):
        x2 = p[:, :2] / p[:, 2:]
    ok = (p[:, 2] > 0) & (x2[:, 0] >= 0) & (x2[:, 0] <= w2 - 1) & (x2[:, 1] >= 0) & (x2[:, 1] <= h2 - 1)
    keep = np.flatnonzero(ok)[: int(n_points)]
    c1, c2 = x1[keep], x2[keep]
    n1 = c1 + rng.normal(0.0, noise_px, c1.shape) if noise_px > 0 else c1.copy()
    n2 = c2 + rng.normal(0.0, noise_px, c2.shape) if noise_px > 0 else c2.copy()
    return SweepPair(i, i + 1, n1, n2, c1, c2, float(np.degrees(pose2[0] - pose1[0])),
                     float(np.degrees(pose2[1] - pose1[1])), float(np.degrees(pose1[1])))


def make_sweep(rng_or_seed=0, n_frames: int = 8, n_points: int = 60, noise_px: float = 0.5, *,
               model: PTZModel | None = None, commanded=None, pan_range_deg=(-20.0, 20.0),
               tilt_range_deg=(-10.0, -2.0), zooms=(0.0,), image_size: tuple[int, int] = (1920, 1080)) -> Sweep:
    """Make a sweep (see the module docstring).

    ``commanded``: rows ``(device pan, device tilt, zoom)`` (N, 3); when None a raster is made by
    :func:`commanded_raster` from ``n_frames``, the angle ranges (degrees) and ``zooms``. ``model``: the true
    camera (default :func:`default_model` at ``image_size``). ``n_points`` matches per consecutive pair
    (fewer when the frames overlap less), Gaussian ``noise_px`` on every matched pixel.
    Raises InputError for commanded values outside the heads' ranges or zooms outside the zoom table.
    """
    rng = as_rng(rng_or_seed)
    noise = as_finite(noise_px, "noise")
    if noise.ndim or not noise >= 0:
        raise InputError(f"noise must be >= 0 px, got {noise_px}")
    noise_px = float(noise)
    n_points = point_count(n_points, MAX_POINTS)
    if model is not None and not isinstance(model, PTZModel):
        raise InputError(f"model must be a PTZModel, got {type(model).__name__}")
    model = model if model is not None else default_model(image_size)
    if model.pan_units is None or model.tilt_units is None or model.image_width is None:
        raise InputError("a sweep model needs pan and tilt unit mappings and an image size")
    cmd = (commanded_raster(model, n_frames, pan_range_deg, tilt_range_deg, zooms) if commanded is None
           else as_finite(commanded, "commanded values"))
    if cmd.ndim != 2 or cmd.shape[1] != 3 or cmd.shape[0] < 2 or not np.all(np.isfinite(cmd)):
        raise InputError(f"commanded values must have shape (N, 3) with N >= 2 and be finite, got {cmd.shape}")
    for axis, col in (("pan", 0), ("tilt", 1)):
        units = getattr(model, f"{axis}_units")
        bad = ~units.in_range(cmd[:, col])
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            raise InputError(f"frame {j}: device {axis} {cmd[j, col]:g} is outside the head's range {units.range}")
    pan_deg = model.pan_units.deg_from_device(cmd[:, 0])
    tilt_deg = model.tilt_units.deg_from_device(cmd[:, 1])
    intr = [model.intrinsics_at(float(z)) for z in cmd[:, 2]]  # one per frame (a few), not per point
    poses = np.radians(np.column_stack([pan_deg, tilt_deg]))
    pairs = [_pair(rng, i, intr[i], intr[i + 1], poses[i], poses[i + 1], n_points, noise_px)
             for i in range(cmd.shape[0] - 1)]
    return Sweep(model, cmd[:, 0].copy(), cmd[:, 1].copy(), cmd[:, 2].copy(), pan_deg, tilt_deg, intr, pairs,
                 float(noise_px))


def unit_pairs(sweep: Sweep, noise_deg: float = 0.0, rng_or_seed=0) -> dict[str, np.ndarray]:
    """Rows ``(device, measured deg)`` (N, 2) for the pan and the tilt axis: the commanded device values and
    the true angles plus Gaussian ``noise_deg`` (what ``ptzcal model fit-units --pairs`` reads)."""
    rng = as_rng(rng_or_seed)
    if np.ndim(as_finite(noise_deg, "angle noise")) or not noise_deg >= 0:
        raise InputError(f"angle noise must be >= 0 deg, got {noise_deg}")
    out = {}
    for axis, dev, deg in (("pan", sweep.device_pan, sweep.pan_deg), ("tilt", sweep.device_tilt, sweep.tilt_deg)):
        noisy = deg + rng.normal(0.0, noise_deg, deg.shape) if noise_deg > 0 else deg.copy()
        out[axis] = np.column_stack([dev, noisy])
    return out


def render_frames(sweep: Sweep, photo: np.ndarray, photo_focal_px: float) -> list[np.ndarray]:
    """Render every frame of ``sweep`` from ``photo`` (an image taken at pan = tilt = 0 with square pixels,
    focal ``photo_focal_px`` and its principal point at its centre): ``H_i = K_i B(ψ_i, τ_i)^T K_photo^-1``
    maps photo pixels to frame pixels (``cv2.warpPerspective``, bilinear; outside the photo is black)."""
    import cv2

    ph, pw = photo.shape[:2]
    k0 = Intrinsics.from_focal(photo_focal_px, pw, ph)
    out = []
    for k, p, t in zip(sweep.intrinsics, np.radians(sweep.pan_deg), np.radians(sweep.tilt_deg), strict=True):
        H = k.K @ base_from_camera(p, t).T @ k0.K_inv
        out.append(cv2.warpPerspective(photo, H / H[2, 2], k.image_size, flags=cv2.INTER_LINEAR))
    return out
