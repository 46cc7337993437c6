"""A multi-image PTZ sweep with known truth (``ptzcal synth sweep``).

A known PTZ camera (a :class:`ptzcal.model.PTZModel`: image size, pan/tilt device-unit mappings and a
zoom table, each step with its own distortion) on a head with known errors (a tilt axis not orthogonal to
the pan axis, a base roll: :mod:`ptzcal.geometry.head`) is commanded through a list of
``(device pan, device tilt, zoom)``. For every frame the sweep records the commanded values, the true
pan/tilt in degrees (``deg = offset + direction * scale * device``, docs/conventions.md "Device units"),
the true camera-to-base rotation ``B_i = Ry(ψ) Rz(δ) Rx(τ) Rz(ρ)`` and the true intrinsics (the zoom table
evaluated at the frame's zoom, PCHIP, distortion included). Between consecutive frames it makes matched
pixels of a pure rotation: a pixel of frame i is undistorted to its ray ``d_i``, turned into frame j by
``R_ij = B_j^T B_i`` and projected with frame j's intrinsics and distortion (``x2 ~ K2 R12 K1^-1 x1`` without
distortion), kept where the ray lies in front of camera j and inside its image, with Gaussian pixel noise
on both sides. Optionally it renders every frame from one photograph taken at the base frame's origin pose
(``B = I``), through the same rays (:func:`render_frames`), with JPEG compression and moving occluders.

Default camera (a typical 1080p PTZ dome): 0.01 degree per device unit on both axes, pan offset
2.5 degrees, tilt counting downwards (``direction = -1``), zoom 0..1 with the focal length growing
geometrically from 1400 to 4200 px, the principal point drifting 3 px over the range, and (with
``k1_range``) the radial distortion k1 going from its wide to its tele value linearly in zoom.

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

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..geometry.camera import Intrinsics
from ..geometry.head import head_rotation
from ..geometry.limits import MAX_HEAD_ERROR_DEG
from ..geometry.validate import as_count, as_finite, as_rng
from ..model import PTZModel, UnitMapping, ZoomStep
from .render import CAMERA_BLUR_PX, jpeg_roundtrip, render_from_photo  # noqa: F401 (jpeg_roundtrip: synth sweep's)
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


@dataclass(frozen=True)
class HeadErrors:
    """The head's own errors in degrees (:mod:`ptzcal.geometry.head`): the tilt axis leaning
    ``tilt_axis_error_deg`` towards the pan axis, the image rolled ``base_roll_deg`` relative to the head."""

    tilt_axis_error_deg: float = 0.0
    base_roll_deg: float = 0.0

    def __post_init__(self):
        for name in ("tilt_axis_error_deg", "base_roll_deg"):
            v = as_finite(getattr(self, name), name.replace("_", " "))
            if v.ndim or not abs(float(v)) < MAX_HEAD_ERROR_DEG:
                raise InputError(f"{name.replace('_', ' ')} must be one angle within "
                                 f"+-{MAX_HEAD_ERROR_DEG:g} deg (exclusive), got {getattr(self, name)!r}")
            object.__setattr__(self, name, float(v))

    def bases(self, pan_deg, tilt_deg) -> np.ndarray:
        """Camera-to-base rotations (N, 3, 3) of the head at true angles (degrees)."""
        return head_rotation(np.radians(pan_deg), np.radians(tilt_deg), np.radians(self.tilt_axis_error_deg),
                             np.radians(self.base_roll_deg))

    def as_dict(self) -> dict:
        return {"tilt_axis_error_deg": self.tilt_axis_error_deg, "base_roll_deg": self.base_roll_deg}


@dataclass
class Sweep:
    """A PTZ sweep: the true model, commanded device values (N,), true angles (N,) in degrees, the true
    intrinsics per frame (list of N :class:`Intrinsics`), the head's errors and the true camera-to-base
    rotation of every frame (N, 3, 3), the matched pairs of consecutive frames, and the pixel noise (px)."""

    model: PTZModel
    device_pan: np.ndarray
    device_tilt: np.ndarray
    zoom: np.ndarray
    pan_deg: np.ndarray
    tilt_deg: np.ndarray
    intrinsics: list[Intrinsics]
    pairs: list[SweepPair]
    noise_px: float
    head: HeadErrors = field(default_factory=HeadErrors)
    bases: np.ndarray | None = None

    @property
    def n_frames(self) -> int:
        return int(self.zoom.shape[0])

    def frame_truth(self) -> list[dict]:
        """One mapping per frame: commanded device values and zoom, true pan/tilt (deg) and intrinsics."""
        out = []
        for i in range(self.n_frames):
            k = self.intrinsics[i]
            row = {"index": i, "device_pan": float(self.device_pan[i]), "device_tilt": float(self.device_tilt[i]),
                   "zoom": float(self.zoom[i]), "pan_deg": float(self.pan_deg[i]),
                   "tilt_deg": float(self.tilt_deg[i]), "intrinsics": k.as_dict()}
            if any(c != 0 for c in k.distortion):
                row["distortion"] = {"model": k.distortion_model, "coefficients": list(k.distortion)}
            if self.head != HeadErrors():
                row["base_from_camera"] = self.bases[i].tolist()
            out.append(row)
        return out


def default_model(image_size: tuple[int, int] = (1920, 1080), focal_range_px: tuple[float, float] = (1400.0, 4200.0),
                  zoom_steps: int = 5, k1_range: tuple[float, float] = (0.0, 0.0),
                  center_drift_px: tuple[float, float] = (3.0, -2.0)) -> PTZModel:
    """The default sweep camera (see the module docstring). ``k1_range``: radial distortion k1 at zoom 0 and
    zoom 1 (linear in zoom, OpenCV plumb_bob with k2 = p1 = p2 = k3 = 0; none when both are 0);
    ``center_drift_px``: principal-point shift (x, y) from the image centre at zoom 1 (linear in zoom)."""
    w, h = (int(v) for v in image_size)
    f0, f1 = (float(v) for v in focal_range_px)
    if not (0 < f0 <= f1) or zoom_steps < 1:
        raise InputError(f"focal range must be 0 < min <= max with >= 1 zoom step, got {focal_range_px}, {zoom_steps}")
    k1_range, drift = as_finite(k1_range, "k1 range"), as_finite(center_drift_px, "principal-point drift")
    if k1_range.shape != (2,) or np.abs(k1_range).max() > 1.0 or drift.shape != (2,) or np.abs(drift).max() > w:
        raise InputError(f"k1 range must be two values within +-1 and the drift two pixel offsets, got "
                         f"{tuple(k1_range.ravel())} and {tuple(drift.ravel())}")
    z = np.linspace(0.0, 1.0, int(zoom_steps)) if zoom_steps > 1 else np.zeros(1)
    f = f0 * (f1 / f0) ** z
    ox, oy = (w - 1) / 2 + drift[0] * z, (h - 1) / 2 + drift[1] * z  # a small optical-axis drift with zoom
    k1 = k1_range[0] + (k1_range[1] - k1_range[0]) * z
    dist = [(float(k), 0.0, 0.0, 0.0, 0.0) if np.any(k1_range != 0) else None for k in k1]
    steps = tuple(ZoomStep(float(zi), float(fi), float(fi), float(xi), float(yi),
                           distortion_model="plumb_bob" if d else None, distortion=d)
                  for zi, fi, xi, yi, d in zip(z, f, ox, oy, dist, strict=True))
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


def commanded_grid(model: PTZModel, zooms, cols: int = 4, rows: int = 3, tilt_center_deg: float = -10.0,
                   spacing: float = 0.3) -> np.ndarray:
    """Commanded rows ``(device pan, device tilt, zoom)`` of a self-calibration sweep: at each zoom a grid of
    ``cols`` pans by ``rows`` tilts around pan 0 and ``tilt_center_deg``, ``spacing`` of the field of view
    apart (so neighbours overlap), visited in snake order (rows alternate direction)."""
    out = []
    for z in as_finite(zooms, "zooms").ravel():  # a handful of zoom steps
        k = model.intrinsics_at(float(z))
        w, h = k.image_size
        fov_h, fov_v = (np.degrees(2 * np.arctan(side / 2 / k.fx)) for side in (w, h))
        pans = (np.arange(cols) - (cols - 1) / 2) * spacing * fov_h
        tilts = tilt_center_deg + (np.arange(rows) - (rows - 1) / 2) * spacing * fov_v
        for r, t in enumerate(tilts):
            for p in (pans if r % 2 == 0 else pans[::-1]):
                out.append([float(model.pan_units.device_from_deg(p)), float(model.tilt_units.device_from_deg(t)),
                            float(z)])
    return np.array(out)


def overlapping_pairs(model: PTZModel, commanded, head: HeadErrors | None = None, fraction: float = 0.6) -> list:
    """Frame pairs ``(i, j)``, i < j, whose optical axes are less than ``fraction`` of the narrower vertical field
    of view apart (they overlap): the pairs a sweep's matching finds."""
    cmd = as_finite(commanded, "commanded values")
    head = head or HeadErrors()
    B = head.bases(model.pan_units.deg_from_device(cmd[:, 0]), model.tilt_units.deg_from_device(cmd[:, 1]))
    axes = B[:, :, 2]
    ev = model.evaluate(cmd[:, 2])
    fov = 2 * np.arctan(model.image_height / 2 / ev["fx"])
    ang = np.arccos(np.clip(axes @ axes.T, -1, 1))
    i, j = np.nonzero(np.triu(ang < fraction * np.minimum(fov[:, None], fov[None, :]), 1))
    return list(zip(i.tolist(), j.tolist(), strict=True))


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


def _has_distortion(k: Intrinsics) -> bool:
    return any(c != 0 for c in k.distortion)


def _project(k: Intrinsics, rays: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (M, 2) of camera rays (M, 3) and a mask of those in front of the camera and inside the image."""
    from ..geometry.aim import pixels_from_rays

    w, h = k.image_size
    front = rays[:, 2] > 1e-9 * np.linalg.norm(rays, axis=1)
    x = np.full((len(rays), 2), -1.0)
    if front.any():
        d = rays[front]
        if _has_distortion(k):  # the distortion polynomial folds far rays back: keep rays inside the image's cone
            lim = _undistorted_radius(k)
            r = np.hypot(d[:, 0], d[:, 1]) / d[:, 2]
            ok = r <= lim
            front[np.flatnonzero(front)[~ok]] = False
            d = d[ok]
        x[front] = pixels_from_rays(k, d) if len(d) else x[front]
    inside = front & (x[:, 0] >= 0) & (x[:, 0] <= w - 1) & (x[:, 1] >= 0) & (x[:, 1] <= h - 1)
    return x, inside


def _undistorted_radius(k: Intrinsics) -> float:
    """1.05 times the largest undistorted normalized radius of the image corners (the lens's field of view)."""
    from ..geometry.aim import rays_from_pixels

    w, h = k.image_size
    corners = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [-0.5, h - 0.5], [w - 0.5, h - 0.5]])
    return 1.05 * float(np.max(np.hypot(*rays_from_pixels(k, corners)[:, :2].T)))


def _pair(rng, i: int, k1: Intrinsics, k2: Intrinsics, bases, n_points: int, noise_px: float,
          true_deg, j: int | None = None) -> SweepPair:
    """Matched pixels of a pure rotation from frame i to frame j (default i + 1; vectorized over the points):
    pixels of frame i, their rays turned by ``R = B2^T B1`` and projected (with distortion) into frame j."""
    from ..geometry.aim import rays_from_pixels

    w1, h1 = k1.image_size
    m = 20 * int(n_points) + 50  # oversample; the overlap of two frames may be small
    x1 = rng.random((m, 2)) * [w1 - 1, h1 - 1]
    R12 = bases[1].T @ bases[0]
    x2, ok = _project(k2, rays_from_pixels(k1, x1) @ R12.T)
    keep = np.flatnonzero(ok)[: int(n_points)]
    c1, c2 = x1[keep], x2[keep]
    n1 = c1 + rng.normal(0.0, noise_px, c1.shape) if noise_px > 0 else c1.copy()
    n2 = c2 + rng.normal(0.0, noise_px, c2.shape) if noise_px > 0 else c2.copy()
    (p1, t1), (p2, t2) = true_deg
    return SweepPair(i, i + 1 if j is None else j, n1, n2, c1, c2, float(p2 - p1), float(t2 - t1), float(t1))


def _checked_commands(model: PTZModel, cmd) -> np.ndarray:
    """The commanded rows (N, 3), refused (InputError naming the frame) outside the heads' ranges."""
    cmd = as_finite(cmd, "commanded values")
    if cmd.ndim != 2 or cmd.shape[1] != 3 or cmd.shape[0] < 2:
        raise InputError(f"commanded values must have shape (N, 3) with N >= 2 and be finite, got {cmd.shape}")
    if cmd.shape[0] > MAX_FRAMES:
        raise InputError(f"a sweep has at most {MAX_FRAMES} frames, got {cmd.shape[0]}")
    for axis, col in (("pan", 0), ("tilt", 1)):
        units = getattr(model, f"{axis}_units")
        bad = ~units.in_range(cmd[:, col])
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            raise InputError(f"frame {j}: device {axis} {cmd[j, col]:g} is outside the head's range {units.range}")
    return cmd


def _sweep_model(model: PTZModel | None, image_size) -> PTZModel:
    if model is not None and not isinstance(model, PTZModel):
        raise InputError(f"model must be a PTZModel, got {type(model).__name__}")
    model = model if model is not None else default_model(image_size)
    if model.pan_units is None or model.tilt_units is None or model.image_width is None:
        raise InputError("a sweep model needs pan and tilt unit mappings and an image size")
    return model


def make_sweep(rng_or_seed=0, n_frames: int = 8, n_points: int = 60, noise_px: float = 0.5, *,
               model: PTZModel | None = None, commanded=None, pan_range_deg=(-20.0, 20.0),
               tilt_range_deg=(-10.0, -2.0), zooms=(0.0,), image_size: tuple[int, int] = (1920, 1080),
               head: HeadErrors | None = None, pairs=None) -> Sweep:
    """Make a sweep (see the module docstring).

    ``commanded``: rows ``(device pan, device tilt, zoom)`` (N, 3); when None a raster is made by
    :func:`commanded_raster` from ``n_frames``, the angle ranges (degrees) and ``zooms``. ``model``: the true
    camera (default :func:`default_model` at ``image_size``). ``head``: the head's errors (default none).
    ``n_points`` matches per consecutive pair (fewer when the frames overlap less), Gaussian ``noise_px`` on
    every matched pixel. ``pairs``: the frame pairs ``(i, j)`` to match (default the consecutive ones; a pair
    whose frames do not overlap gets no matches). Raises InputError for commanded values outside the heads'
    ranges or zooms outside the zoom table.
    """
    rng = as_rng(rng_or_seed)
    noise = as_finite(noise_px, "noise")
    if noise.ndim or not noise >= 0:
        raise InputError(f"noise must be >= 0 px, got {noise_px}")
    noise_px = float(noise)
    n_points = point_count(n_points, MAX_POINTS)
    head = HeadErrors() if head is None else head
    if not isinstance(head, HeadErrors):
        raise InputError(f"head must be a HeadErrors, got {type(head).__name__}")
    model = _sweep_model(model, image_size)
    cmd = _checked_commands(model, commanded_raster(model, n_frames, pan_range_deg, tilt_range_deg, zooms)
                            if commanded is None else commanded)
    pan_deg = model.pan_units.deg_from_device(cmd[:, 0])
    tilt_deg = model.tilt_units.deg_from_device(cmd[:, 1])
    intr = [model.intrinsics_at(float(z)) for z in cmd[:, 2]]  # one per frame (a few), not per point
    bases = head.bases(pan_deg, tilt_deg)
    n = cmd.shape[0]
    which = [(i, i + 1) for i in range(n - 1)] if pairs is None else [(int(i), int(j)) for i, j in pairs]
    if any(not (0 <= i < n and 0 <= j < n and i != j) for i, j in which):
        raise InputError(f"pairs must be (i, j) frame indices 0..{n - 1} with i != j, got {pairs!r:.80}")
    pairs = [_pair(rng, i, intr[i], intr[j], bases[[i, j]], n_points, noise_px,
                   ((pan_deg[i], tilt_deg[i]), (pan_deg[j], tilt_deg[j])), j) for i, j in which]
    return Sweep(model, cmd[:, 0].copy(), cmd[:, 1].copy(), cmd[:, 2].copy(), pan_deg, tilt_deg, intr, pairs,
                 float(noise_px), head, bases)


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


def render_frames(sweep: Sweep, photo: np.ndarray, photo_focal_px: float, jpeg_quality: int | None = None,
                  interpolation: str = "linear", anti_alias: bool = True) -> list[np.ndarray]:
    """Render every frame of ``sweep`` from ``photo`` (an image taken at the base pose ``B = I`` with square
    pixels, focal ``photo_focal_px`` and its principal point at its centre, no distortion), by
    :func:`ptzcal.synth.render.render_from_photo`.

    Each frame pixel is undistorted to its ray ``d`` (frame intrinsics and distortion), turned into the photo's
    frame by ``B_i d`` and projected into the photo; ``cv2.remap`` samples it there (bilinear or Lanczos-4;
    outside the photo is black). Without distortion this is ``cv2.warpPerspective`` with
    ``H = K_i B_i^T K_photo^-1``.

    ``anti_alias`` (default): a camera's lens and pixels low-pass the scene before it is sampled; a remap of the
    photo does not, and a frame that samples it ``s = photo_focal / fx > 1`` photo pixels apart (a wide zoom) would
    alias its fine texture into patterns that move with the sampling phase, not with the scene: features on them
    are located with errors correlated between frames that no camera makes (on the benchmark's quick sweep they
    biased the focal length against the unit scale by 0.07 %). The photo is taken to carry ``CAMERA_BLUR_PX`` of
    blur, and each frame to see the scene with the same blur in its own pixels: the photo is blurred by a Gaussian
    of ``CAMERA_BLUR_PX sqrt(s^2 - 1)`` photo pixels before the frame samples it (at the frame's centre; nothing
    where ``s <= 1``, the tele frames that magnify it).

    ``jpeg_quality`` (1..100): each frame goes through JPEG compression at that quality, as a camera's stream does.
    """
    ph, pw = photo.shape[:2]
    return render_from_photo(photo, Intrinsics.from_focal(photo_focal_px, pw, ph), sweep.intrinsics, sweep.bases,
                             interpolation=interpolation, camera_blur_px=CAMERA_BLUR_PX if anti_alias else 0.0,
                             jpeg_quality=jpeg_quality)


def add_occluders(frames: list[np.ndarray], fraction: float, rng_or_seed=0, size_fraction: float = 0.12
                  ) -> list[dict]:
    """Paste moving occluders (people, cars) into ``fraction`` of the frames, in place.

    Each chosen frame gets two rectangles of random texture (high-contrast noise blobs, so they make features
    that match between frames), each ``size_fraction`` of the image's shorter side to twice that, at random
    positions that differ from frame to frame: features on them do not follow the camera's rotation.
    Returns one ``{"frame": i, "boxes": [[x, y, w, h], ...]}`` per occluded frame.
    """
    import cv2

    rng = as_rng(rng_or_seed)
    frac = float(as_finite(fraction, "occluder fraction"))
    if not 0 <= frac <= 1:
        raise InputError(f"occluder fraction must be in [0, 1], got {fraction}")
    n = len(frames)
    chosen = np.sort(rng.choice(n, size=int(round(frac * n)), replace=False)) if n else np.zeros(0, int)
    texture = rng.integers(0, 256, (64, 64), dtype=np.uint8)
    out = []
    for i in chosen:  # a handful of frames, two boxes each
        img = frames[int(i)]
        h, w = img.shape[:2]
        boxes = []
        for _ in range(2):
            side = int(min(w, h) * size_fraction * (1 + rng.random()))
            bw, bh = max(side, 4), max(int(side * (0.6 + rng.random())), 4)
            x, y = int(rng.integers(0, max(w - bw, 1))), int(rng.integers(0, max(h - bh, 1)))
            patch = cv2.resize(np.roll(texture, rng.integers(0, 64, 2), axis=(0, 1)), (bw, bh),
                               interpolation=cv2.INTER_NEAREST)
            img[y:y + bh, x:x + bw] = patch[..., None] if img.ndim == 3 else patch
            boxes.append([x, y, bw, bh])
        out.append({"frame": int(i), "boxes": boxes})
    return out
