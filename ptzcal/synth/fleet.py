"""A synthetic fleet with known drift (``ptzcal synth fleet``): rendered preset pairs of a real photograph.

Camera ``c``, preset ``p`` looks at its own part of the photograph (a random crop, resized to the image size)
from its own absolute tilt (uniform in :data:`PRESET_TILT_DEG`, written to the manifest). Its reference and
current frames are both rendered from that crop with the exact rotation homography
(:func:`ptzcal.synth.pair.render_views`), the current one after the head drifted by a known ``(pan, tilt)``; a
``drifted_fraction`` of the cameras drift (every preset of a drifted camera by the same amount: a knocked
mount), the others do not move. A ``zoomed_fraction`` of the cameras also zoomed: their current frames are
rendered with the focal length times a known ratio (1 to ``max_zoom_change`` away from 1, either way: a lens
that crept or a preset recalled at another zoom). Each frame gets its own sensor noise and JPEG compression, so
that no two frames are identical. ``broken`` cameras get one failure each, in turn: ``missing`` (the current
frame does not exist), ``corrupt`` (a truncated PNG), ``blank`` (a featureless frame: a covered lens).

>>> import numpy as np
>>> photo = np.random.default_rng(0).integers(0, 255, (240, 320), dtype=np.uint8)
>>> f = make_fleet(photo, 3, seed=1, size=(160, 120), focal_px=150.0, broken=1)
>>> [(p.camera, p.broken) for p in f.presets][:3]
[('cam001', ''), ('cam001', ''), ('cam002', 'missing')]
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..geometry.camera import Intrinsics
from ..geometry.validate import as_count, as_finite, as_positive, as_rng
from .pair import crop_resize, render_views

BROKEN_KINDS = ("missing", "corrupt", "blank")
MAX_CAMERAS = 100_000
PRESET_TILT_DEG = (-35.0, 10.0)  # presets look down at the scene, some a little up


@dataclass
class SynthPreset:
    """One job of the fleet: its frames (None for a ``missing`` current frame) and its true drift (degrees)."""

    camera: str
    preset: str
    reference: np.ndarray
    current: np.ndarray | None
    pan_deg: float
    tilt_deg: float
    preset_tilt_deg: float = 0.0  # absolute tilt of the reference frame
    broken: str = ""  # "" or one of BROKEN_KINDS
    zoom_ratio: float = 1.0  # focal length of the current frame over the reference's


@dataclass
class SynthFleet:
    intrinsics: Intrinsics
    presets: list[SynthPreset] = field(default_factory=list)

    def truth(self) -> list[dict]:
        return [{"camera": p.camera, "preset": p.preset, "drifted": bool(p.pan_deg or p.tilt_deg),
                 "pan_deg": p.pan_deg, "tilt_deg": p.tilt_deg, "preset_tilt_deg": p.preset_tilt_deg,
                 "zoom_ratio": p.zoom_ratio, "broken": p.broken} for p in self.presets]


def make_fleet(photo: np.ndarray, n_cameras: int, *, seed=0, presets: int = 2, size=(640, 480),
               focal_px: float = 700.0, drifted_fraction: float = 0.3, max_drift_deg: float = 2.0,
               broken: int = 0, noise: float = 2.0, jpeg_quality: int = 90, zoomed_fraction: float = 0.0,
               max_zoom_change: float = 0.03) -> SynthFleet:
    """``n_cameras`` cameras with ``presets`` presets each, rendered from ``photo`` (an (H, W[, C]) array).

    Drift of a drifted camera: a direction uniform on the circle and a size uniform in
    [0.2, ``max_drift_deg``] degrees. Zoom of a zoomed camera (chosen independently of the drifted ones): a
    ratio ``1 +- u``, u uniform in [0.01, ``max_zoom_change``], the sign at random. ``noise``: Gaussian sensor
    noise (grey levels) before JPEG compression at ``jpeg_quality``. A fleet without zoomed cameras draws the
    same random numbers as before zoom existed (the same seed gives the same fleet).
    """
    rng = as_rng(seed)
    n_cameras = as_count(n_cameras, "n_cameras")
    presets = as_count(presets, "presets")
    if n_cameras * presets > MAX_CAMERAS:
        raise InputError(f"at most {MAX_CAMERAS} presets in a synthetic fleet, got {n_cameras * presets}")
    broken = as_count(broken, "broken", minimum=0)
    if broken > n_cameras:
        raise InputError(f"broken ({broken}) cannot exceed the number of cameras ({n_cameras})")
    fraction = _fraction(drifted_fraction, "drifted_fraction")
    zoomed_fraction = _fraction(zoomed_fraction, "zoomed_fraction")
    max_zoom_change = float(as_finite(max_zoom_change, "max_zoom_change"))
    if not 0.01 <= max_zoom_change <= 0.5:
        raise InputError(f"max_zoom_change must be in [0.01, 0.5] (a fraction of the focal length), got "
                         f"{max_zoom_change}")
    w, h = int(size[0]), int(size[1])
    cam = Intrinsics.from_focal(as_positive(focal_px, "focal_px", "pixels"), w, h)
    drifted = set(rng.choice(n_cameras, size=round(fraction * n_cameras), replace=False).tolist())
    broken_at = {int(c): BROKEN_KINDS[k % len(BROKEN_KINDS)]
                 for k, c in enumerate(rng.choice(n_cameras, size=broken, replace=False))}
    zoomed = set()
    if zoomed_fraction > 0:  # no draw otherwise: fleets without zoom are those of earlier versions
        zoomed = set(rng.choice(n_cameras, size=round(zoomed_fraction * n_cameras), replace=False).tolist())
    fleet = SynthFleet(cam)
    for c in range(n_cameras):  # a camera at a time: each renders two frames per preset
        pan, tilt = _drift(rng, max_drift_deg) if c in drifted else (0.0, 0.0)
        ratio = _zoom(rng, max_zoom_change) if c in zoomed else 1.0
        for p in range(presets):
            preset_tilt = float(rng.uniform(*PRESET_TILT_DEG))
            ref, cur = _views(photo, rng, cam, pan, tilt, preset_tilt, noise, jpeg_quality, ratio)
            kind = broken_at.get(c, "") if p == 0 else ""
            fleet.presets.append(SynthPreset(f"cam{c + 1:03d}", str(p + 1), ref, _broken(cur, kind), pan, tilt,
                                             preset_tilt, kind, ratio))
    return fleet


def _fraction(value, name: str) -> float:
    fraction = float(as_finite(value, name))
    if not 0 <= fraction <= 1:
        raise InputError(f"{name} must be in [0, 1], got {value}")
    return fraction


def _zoom(rng, max_zoom_change: float) -> float:
    change = rng.uniform(0.01, max_zoom_change)
    return float(1.0 + change if rng.random() < 0.5 else 1.0 - change)


def _drift(rng, max_drift_deg: float) -> tuple[float, float]:
    size = rng.uniform(0.2, max(float(max_drift_deg), 0.2))
    a = rng.uniform(0, 2 * np.pi)
    return float(size * np.cos(a)), float(size * np.sin(a))


def _views(photo, rng, cam: Intrinsics, pan_deg: float, tilt_deg: float, preset_tilt_deg: float, noise: float,
           quality: int, ratio: float = 1.0):
    """Reference and current frame of one preset: a random crop of ``photo`` seen by ``cam`` (the current frame
    at ``ratio`` times its focal length)."""
    h, w = photo.shape[:2]
    scale = rng.uniform(0.6, 0.9)
    cw, ch = max(int(w * scale), 8), max(int(h * scale), 8)
    x0, y0 = rng.integers(0, w - cw + 1), rng.integers(0, h - ch + 1)
    crop = crop_resize(photo[y0:y0 + ch, x0:x0 + cw], cam.image_width, cam.image_height)
    if ratio == 1.0:
        v1, v2, _ = render_views(crop, np.radians(pan_deg), np.radians(tilt_deg), cam.fx, np.radians(preset_tilt_deg))
    else:
        v1, v2 = _zoomed_views(crop, cam, np.radians(pan_deg), np.radians(tilt_deg), np.radians(preset_tilt_deg), ratio)
    return _sensor(v1, rng, noise, quality), _sensor(v2, rng, noise, quality)


def _zoomed_views(image, cam: Intrinsics, pan: float, tilt: float, first_tilt: float, ratio: float):
    """Both views as :func:`ptzcal.synth.pair.render_views` renders them (each a Lanczos warp of the photograph,
    taken as a virtual camera at the half-way pose), view 2 with the focal length times ``ratio``; the virtual
    camera's focal length is their geometric mean, so neither view is magnified more than the other. View k is
    ``H_k = K_k B_k^T B_s K_s^-1``; so ``x_2 ~ K_2 B_2^T B_1 K_1^-1 x_1``."""
    import cv2

    from ..geometry.homography import rotation_homography
    from ..geometry.rotations import base_from_camera

    h, w = image.shape[:2]
    K1, K2 = cam.K, cam.replace(fx=cam.fx * ratio, fy=cam.fy * ratio).K
    Ks = cam.replace(fx=cam.fx * np.sqrt(ratio), fy=cam.fy * np.sqrt(ratio)).K
    B1, B2 = base_from_camera(0.0, first_tilt), base_from_camera(pan, first_tilt + tilt)
    Bs = base_from_camera(pan / 2.0, first_tilt + tilt / 2.0)
    return tuple(cv2.warpPerspective(image, rotation_homography(Ks, B.T @ Bs, K), (w, h), flags=cv2.INTER_LANCZOS4,
                                     borderMode=cv2.BORDER_CONSTANT) for B, K in ((B1, K1), (B2, K2)))


def _sensor(view: np.ndarray, rng, noise: float, quality: int) -> np.ndarray:
    import cv2

    noisy = np.clip(view + rng.normal(0.0, noise, view.shape), 0, 255).astype(np.uint8)
    ok, buf = cv2.imencode(".jpg", noisy, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    return cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)


def _broken(current: np.ndarray, kind: str):
    if kind == "missing":
        return None
    if kind == "blank":
        return np.full_like(current, 128)
    return current  # "corrupt": written truncated by the file writer


__all__ = ["BROKEN_KINDS", "SynthFleet", "SynthPreset", "make_fleet"]
