"""Frames of a camera rendered from one real photograph: the renderer of ``ptzcal synth sweep``
(:func:`ptzcal.synth.sweep.render_frames`) and of the zoom pairs (:func:`ptzcal.synth.pair.render_zoom_pair`,
benchmarks/bench_zoom_pair.py).

The photograph is the view of a camera with intrinsics ``photo_intrinsics`` (no distortion) at the base-from-camera
rotation ``photo_base`` (default the base pose, ``B = I``). Each frame pixel is undistorted to its ray ``d`` (the
frame's intrinsics and distortion), turned into the photograph's frame by ``photo_base^T B_i d`` and projected into
it; without distortion this is ``cv2.warpPerspective`` with ``H = K_i B_i^T photo_base K_photo^-1``, with it
``cv2.remap``. Two blurs, both Gaussian, both optional:

- ``psf_px``: a lens PSF, in photograph pixels, applied to the photograph once (the benchmark's zoom pairs, whose
  photograph sits at the first frame's pixel density: 0.7 px);
- ``camera_blur_px``: anti-aliasing for frames that sample the photograph ``s = photo_focal / fx > 1`` photograph
  pixels apart (a wide zoom): the photograph is blurred by ``camera_blur_px sqrt(s^2 - 1)`` photograph pixels
  before such a frame samples it (:func:`anti_alias_sigma`; ``CAMERA_BLUR_PX`` = 0.5 for the sweep, 0: none).

Then optional Gaussian sensor noise and a JPEG round trip per frame.

>>> import numpy as np
>>> from ptzcal.geometry.camera import Intrinsics
>>> photo = np.random.default_rng(0).integers(0, 255, (120, 160), dtype=np.uint8)
>>> cam = Intrinsics.from_focal(150.0, 160, 120)
>>> frames = render_from_photo(photo, cam, [cam], [np.eye(3)])
>>> frames[0].shape, bool(np.array_equal(frames[0][10:-10, 10:-10], photo[10:-10, 10:-10]))
((120, 160), True)
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

#: the blur (px, Gaussian sigma) a camera's optics and pixels leave in its own image: Lowe's assumption for SIFT
CAMERA_BLUR_PX = 0.5


def anti_alias_sigma(photo_focal_px: float, frame_focal_px: float, camera_blur_px: float = CAMERA_BLUR_PX) -> float:
    """Gaussian sigma (photograph px) of the anti-aliasing: ``camera_blur_px sqrt(s^2 - 1)`` with
    ``s = photo_focal / frame_focal`` the photograph pixels per frame pixel, 0 where ``s <= 1`` (rounded to 1e-3 px,
    so that the frames of one zoom step share one blur).

    >>> anti_alias_sigma(1000.0, 500.0), anti_alias_sigma(500.0, 1000.0)
    (0.866, 0.0)
    """
    s = float(photo_focal_px) / float(frame_focal_px)
    return round(camera_blur_px * float(np.sqrt(s * s - 1)), 3) if s > 1 else 0.0


def render_from_photo(photo: np.ndarray, photo_intrinsics, cameras, bases, photo_base: np.ndarray | None = None,
                      interpolation: str = "linear", psf_px: float = 0.0, camera_blur_px: float = CAMERA_BLUR_PX,
                      noise_gray: float = 0.0, rng=None, jpeg_quality: int | None = None) -> list[np.ndarray]:
    """Frames (one per camera, of its image size and of ``photo``'s type and channels) of cameras with intrinsics
    ``cameras`` (:class:`ptzcal.geometry.camera.Intrinsics`, distortion included) and base-from-camera rotations
    ``bases`` (3, 3), rendered from ``photo`` (module docstring). ``interpolation``: ``linear`` or ``lanczos``
    (Lanczos-4); outside the photograph is black. ``noise_gray``: Gaussian noise (grey levels, drawn from ``rng``)
    added to each frame before its JPEG round trip at ``jpeg_quality`` (1..100; None: none)."""
    import cv2

    if jpeg_quality is not None and not (isinstance(jpeg_quality, (int, np.integer)) and 1 <= jpeg_quality <= 100):
        raise InputError(f"JPEG quality must be an integer 1..100, got {jpeg_quality!r}")
    flags = {"linear": cv2.INTER_LINEAR, "lanczos": cv2.INTER_LANCZOS4}.get(interpolation)
    if flags is None:
        raise InputError(f"interpolation must be 'linear' or 'lanczos', got {interpolation!r}")
    if noise_gray > 0 and rng is None:
        raise InputError("noise_gray needs an rng to draw the noise from")
    k0 = photo_intrinsics
    lens = cv2.GaussianBlur(photo, (0, 0), psf_px) if psf_px > 0 else photo
    out, blurred = [], {}
    for k, B in zip(cameras, bases, strict=True):
        sigma = anti_alias_sigma(k0.fx, k.fx, camera_blur_px) if camera_blur_px > 0 else 0.0
        if sigma not in blurred:  # one blur per zoom step
            blurred[sigma] = cv2.GaussianBlur(lens, (0, 0), sigma) if sigma > 0 else lens
        src = blurred[sigma]
        if any(c != 0 for c in k.distortion):
            seen_from = B if photo_base is None else photo_base.T @ B
            img = cv2.remap(src, *photo_map(k, seen_from, k0), flags, borderMode=cv2.BORDER_CONSTANT)
        else:
            M = k.K @ B.T if photo_base is None else k.K @ B.T @ photo_base
            H = M @ k0.K_inv
            img = cv2.warpPerspective(src, H / H[2, 2], k.image_size, flags=flags)
        if noise_gray > 0:
            img = np.clip(img + rng.normal(0.0, noise_gray, img.shape), 0, 255).astype(np.uint8)
        out.append(jpeg_roundtrip(img, jpeg_quality) if jpeg_quality is not None else img)
    return out


def photo_map(k, B: np.ndarray, k0) -> tuple[np.ndarray, np.ndarray]:
    """``cv2.remap`` maps (H, W) float32: the photograph pixel (intrinsics ``k0``, at the base pose) seen by every
    pixel of a frame with intrinsics ``k`` (distortion included) and camera-to-base rotation ``B``; -1 where the ray
    points away from the photograph."""
    from ..geometry.aim import rays_from_pixels

    w, h = k.image_size
    uu, vv = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    px = np.column_stack([uu.ravel(), vv.ravel()])
    c = np.asarray(k.distortion, dtype=np.float64)
    if c.size == 5 and not np.any(c[2:]) and k.skew == 0:  # radial k1, k2 only: vectorized Newton, as exact
        xy = (px - [k.ox, k.oy]) / [k.fx, k.fy]
        rd = np.hypot(xy[:, 0], xy[:, 1])
        r = rd.copy()
        for _ in range(8):  # r (1 + k1 r^2 + k2 r^4) = rd
            r2 = r * r
            r = r - (r * (1 + r2 * (c[0] + c[1] * r2)) - rd) / (1 + r2 * (3 * c[0] + 5 * c[1] * r2))
        xy = xy * np.where(rd > 0, r / np.where(rd > 0, rd, 1), 1)[:, None]
        d = xy[:, :1] * B[:, 0] + xy[:, 1:] * B[:, 1] + B[:, 2]  # [x, y, 1] B^T without a (threaded) BLAS call
    else:
        rays = rays_from_pixels(k, px)
        d = rays[:, :1] * B[:, 0] + rays[:, 1:2] * B[:, 1] + rays[:, 2:] * B[:, 2]
    K0 = k0.K
    p = d[:, :1] * K0[:, 0] + d[:, 1:2] * K0[:, 1] + d[:, 2:] * K0[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.where(p[:, 2:] > 1e-9, p[:, :2] / p[:, 2:], -1e6)
    x = np.clip(x, -1e6, 1e6)  # float32 maps: keep far-away values finite (remap sees them as outside)
    return x[:, 0].reshape(h, w).astype(np.float32), x[:, 1].reshape(h, w).astype(np.float32)


def jpeg_roundtrip(image: np.ndarray, quality: int) -> np.ndarray:
    """``image`` encoded as JPEG at ``quality`` (1..100) and decoded again (``cv2.imencode`` / ``imdecode``)."""
    import cv2

    ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise InputError(f"JPEG encoding failed for an image of shape {image.shape}")
    return cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)


__all__ = ["CAMERA_BLUR_PX", "anti_alias_sigma", "jpeg_roundtrip", "photo_map", "render_from_photo"]
