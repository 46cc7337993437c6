"""Rendered rotation pairs: a real photograph as view 1, and view 2 of the same camera turned by a known
pan and tilt, rendered with ``cv2.warpPerspective`` and the exact homography ``H = K R12 K^-1``.

``R12 = relative_rotation(0, τ1, ψ, τ1 + τ)`` (docs/conventions.md) with ``K`` from the focal length,
square pixels and the principal point at the image centre. Pixels of view 2 with no source are black.

:func:`render_views` is the fairer test for an estimator: BOTH views are rendered from the photograph by
a warp (the photograph is a virtual camera half-way between the two poses), with the same interpolation
(Lanczos-4 by default), so neither view is sharper than the other. With ``render_pair``'s original pixels
against a bicubic-interpolated view 2, the interpolation moves SIFT positions by a few hundredths of a
pixel coherently over the image, which biased self-calibrated focal lengths by up to 4 % at a 0.1 degree
pan (docs/pan.md, "What was measured").

:func:`render_zoom_pair` renders the zoom pairs of benchmarks/bench_zoom_pair.py (:class:`ZoomPairScene`: the
focal length changes 1.5x between the frames, the photograph band-limited and blurred by a lens PSF, through
:func:`ptzcal.synth.render.render_from_photo`), :func:`zoom_pair_errors` scores a fit of one against its truth;
:func:`pan_monte_carlo` checks ``estimate_rotation``'s standard errors over random moves of :func:`render_views`.

>>> import numpy as np
>>> img = np.random.default_rng(0).integers(0, 255, (120, 160), dtype=np.uint8)
>>> view2, truth = render_pair(img, np.radians(2.0), 0.0, 150.0)
>>> view2.shape, truth["pan_deg"]
((120, 160), 2.0)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..geometry.camera import Intrinsics
from ..geometry.homography import rotation_homography
from ..geometry.rotations import relative_rotation
from ..geometry.validate import as_finite, as_positive


def _check_view_args(image, focal_px, *angles) -> float:
    """InputError unless ``image`` is a non-empty (H, W[, C]) array, the focal length positive and angles finite."""
    if not isinstance(image, np.ndarray) or image.ndim not in (2, 3) or image.size == 0 or \
            image.dtype.kind not in "uif" or (image.ndim == 3 and image.shape[2] not in (3, 4)):
        raise InputError(f"the photograph must be a non-empty (H, W), (H, W, 3) or (H, W, 4) array, got "
                         f"{getattr(image, 'shape', type(image).__name__)}")
    for a in angles:
        if np.ndim(as_finite(a, "angle")) != 0:
            raise InputError(f"angles must be single numbers (radians), got {a!r}")
    return as_positive(focal_px, "focal length", "pixels")


def crop_resize(image: np.ndarray, width: int, height: int) -> np.ndarray:
    """Centre-crop ``image`` to the aspect ratio ``width / height``, then resize to (width, height) (INTER_AREA)."""
    import cv2

    h, w = image.shape[:2]
    if width <= 0 or height <= 0:
        raise InputError(f"size must be positive, got {width}x{height}")
    if w * height > h * width:  # too wide: crop columns
        cw = round(h * width / height)
        x0 = (w - cw) // 2
        image = image[:, x0:x0 + cw]
    else:
        ch = round(w * height / width)
        y0 = (h - ch) // 2
        image = image[y0:y0 + ch]
    interp = cv2.INTER_AREA if image.shape[1] >= width else cv2.INTER_CUBIC
    return cv2.resize(image, (width, height), interpolation=interp)


def render_pair(image: np.ndarray, pan: float, tilt: float, focal_px: float, first_tilt: float = 0.0,
                interpolation: int | None = None):
    """View 2 of ``image`` after the head turns by ``pan``, ``tilt`` (radians) from absolute tilt ``first_tilt``.

    Returns ``(view2, truth)``: the rendered image (same size and type) and a mapping with pan_deg,
    tilt_deg, first_tilt_deg, focal_px, the intrinsics, R12 and the homography H (pixels 1 -> 2).
    ``interpolation``: an OpenCV flag (default ``cv2.INTER_CUBIC``).
    """
    import cv2

    focal_px = _check_view_args(image, focal_px, pan, tilt, first_tilt)
    h, w = image.shape[:2]
    cam = Intrinsics.from_focal(float(focal_px), w, h)
    R12 = relative_rotation(0.0, first_tilt, pan, first_tilt + tilt)
    H = rotation_homography(cam.K, R12)
    # warpPerspective maps dst(x) = src(H^-1 x): passing H renders view 2 from view 1
    flags = cv2.INTER_CUBIC if interpolation is None else interpolation
    view2 = cv2.warpPerspective(image, H, (w, h), flags=flags, borderMode=cv2.BORDER_CONSTANT)
    return view2, _truth(pan, tilt, first_tilt, cam, R12)


def _truth(pan, tilt, first_tilt, cam: Intrinsics, R12) -> dict:
    """The truth mapping of a rendered pair (degrees at the edge; R12 and H map view 1 to view 2)."""
    return {"pan_deg": float(np.degrees(pan)), "tilt_deg": float(np.degrees(tilt)),
            "first_tilt_deg": float(np.degrees(first_tilt)), "focal_px": cam.fx,
            "image_width": cam.image_width, "image_height": cam.image_height, "intrinsics": cam.as_dict(),
            "R12": R12, "homography": rotation_homography(cam.K, R12)}


def render_views(image: np.ndarray, pan: float, tilt: float, focal_px: float, first_tilt: float = 0.0,
                 interpolation: int | None = None):
    """Both views of a head turning by ``pan``, ``tilt`` (radians) from absolute tilt ``first_tilt``, each a warp.

    The photograph is taken as the view of a virtual camera at the half-way pose
    ``(pan / 2, first_tilt + tilt / 2)``; view k is rendered from it by ``H_k = K B_k^T B_s K^-1``
    (``B = base_from_camera``), with the same ``interpolation`` (default ``cv2.INTER_LANCZOS4``) for both.
    Returns ``(view1, view2, truth)``; ``truth`` as in :func:`render_pair` (R12 and H map view 1 to view 2).

    >>> import numpy as np
    >>> img = np.random.default_rng(0).integers(0, 255, (120, 160), dtype=np.uint8)
    >>> v1, v2, truth = render_views(img, np.radians(2.0), 0.0, 150.0)
    >>> v1.shape, v2.shape, truth["pan_deg"]
    ((120, 160), (120, 160), 2.0)
    """
    import cv2

    from ..geometry.rotations import base_from_camera

    focal_px = _check_view_args(image, focal_px, pan, tilt, first_tilt)
    h, w = image.shape[:2]
    cam = Intrinsics.from_focal(float(focal_px), w, h)
    B1, B2 = base_from_camera(0.0, first_tilt), base_from_camera(pan, first_tilt + tilt)
    Bs = base_from_camera(pan / 2.0, first_tilt + tilt / 2.0)
    flags = cv2.INTER_LANCZOS4 if interpolation is None else interpolation
    views = [cv2.warpPerspective(image, rotation_homography(cam.K, B.T @ Bs), (w, h), flags=flags,
                                 borderMode=cv2.BORDER_CONSTANT) for B in (B1, B2)]
    return views[0], views[1], _truth(pan, tilt, first_tilt, cam, B2.T @ B1)


@dataclass(frozen=True)
class ZoomPairScene:
    """The zoom pairs of :func:`render_zoom_pair` (benchmarks/bench_zoom_pair.py and tests/test_zoom_pan.py).

    Two ``width`` x ``height`` frames whose focal length goes from ``f0_px`` times the base zoom to ``ratio`` times
    that, turned by a quarter of the field of view in pan and a tenth in tilt about ``tilt_deg``, principal points
    off the centre. The photograph faces the pair's mean direction at the first frame's pixel density, downscaled
    (INTER_AREA) to at most ``photo_width`` frame widths and by at least ``photo_band_limit``: resampling detail
    near the photograph's own Nyquist limit (Lanczos-4, at the first frame's pixel density) errs by amounts that
    depend on the sub-pixel phase, a smooth error field over the frame that a lens (which blurs before the sensor
    samples) does not make: measured, it doubled the focal scatter at 10x on panorama-outdoor1 (1.0 % against
    0.48 % band-limited). ``psf_px``: Gaussian sigma (px of the first frame) of the lens and pixel blur applied to
    the photograph before the frames are resampled from it (:mod:`ptzcal.synth.render`): without it, the
    interpolation errs by a smooth field that depends on the sub-pixel phase (the render's error, not the camera's).
    The focal length of a narrow pair is that sensitive to it: measured on the Monte Carlo at 10x to 15x (sf-pair,
    20 trials), the focal scatter is 1.23 % with an exact cubic-spline render, 0.26 % with Lanczos-4 and the
    INTER_AREA band limit alone, 0.22 % with this blur (and the standard errors match the scatter only with it).
    Frames go through JPEG at ``jpeg_quality``."""

    f0_px: float = 900.0
    width: int = 960
    height: int = 720
    ratio: float = 1.5
    tilt_deg: float = -4.0
    photo_width: float = 1.7
    photo_band_limit: float = 0.8
    jpeg_quality: int = 95
    psf_px: float = 0.7


def render_zoom_pair(photo, zoom: float, rng=None, noise_gray: float = 0.0, psf_px: float | None = None,
                     scene: ZoomPairScene = ZoomPairScene()):
    """Truth and rendered gray frames of one zoom pair (:class:`ZoomPairScene`) at base ``zoom`` from ``photo``
    (BGR): ``(sweep, model, [frame 1, frame 2])``, the sweep with the truth (its intrinsics, bases, pairs), the model
    with the principal points at the two zoom readings 0 and 1. With ``rng`` the pair's direction is jittered (up to
    a twentieth of the field of view: other pixels of the photograph, another sampling) and Gaussian noise of
    ``noise_gray`` grey levels is added to each frame before its JPEG compression (a Monte Carlo trial).
    ``psf_px``: the lens blur (default ``scene.psf_px``; 0: none)."""
    import cv2

    from ..geometry.head import head_rotation
    from ..model import PTZModel, UnitMapping, ZoomStep
    from .render import render_from_photo
    from .sweep import make_sweep

    W, H = scene.width, scene.height
    f1, f2 = scene.f0_px * zoom, scene.f0_px * zoom * scene.ratio
    fov = np.degrees(2 * np.arctan(W / 2 / f1))
    steps = (ZoomStep(0.0, f1, f1, (W - 1) / 2 + 6.0, (H - 1) / 2 - 4.0),
             ZoomStep(1.0, f2, f2, (W - 1) / 2 + 3.0, (H - 1) / 2 - 2.0))
    model = PTZModel(camera_name="bench", image_width=W, image_height=H, zoom_table=steps,
                     pan_units=UnitMapping(1.0), tilt_units=UnitMapping(1.0))
    pan, tilt = 0.25 * fov, 0.1 * fov
    dp, dt = (0.0, 0.0) if rng is None else rng.uniform(-0.05 * fov, 0.05 * fov, 2)
    s = make_sweep(0, n_points=1, model=model, commanded=[[dp - pan / 2, scene.tilt_deg + dt - tilt / 2, 0.0],
                                                          [dp + pan / 2, scene.tilt_deg + dt + tilt / 2, 1.0]])
    # the photograph faces the pair's mean direction (pan 0, tilt tilt_deg), at the first frame's pixel density
    ph, pw = photo.shape[:2]
    scale = min(scene.photo_band_limit, scene.photo_width * W / pw)
    small = cv2.resize(photo, (round(pw * scale), round(ph * scale)), interpolation=cv2.INTER_AREA)
    k_photo = Intrinsics.from_focal(f1, small.shape[1], small.shape[0])
    frames = render_from_photo(small, k_photo, s.intrinsics, s.bases, head_rotation(0.0, np.radians(scene.tilt_deg)),
                               "lanczos", scene.psf_px if psf_px is None else psf_px, noise_gray=noise_gray, rng=rng,
                               jpeg_quality=scene.jpeg_quality)
    return s, model, [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in frames]


def zoom_pair_errors(fit, sweep) -> tuple[dict, dict]:
    """Errors of a zoom-aware fit (:class:`ptzcal.geometry.zoom_pair.ZoomRotationFit`) of a pair from
    :func:`render_zoom_pair` against its truth ``sweep``, and their standard errors: ``(err, se)``, each with ``f1``,
    ``f2``, ``ratio`` (per cent) and ``pan``, ``tilt`` (degrees)."""
    true_f = [k.fx for k in sweep.intrinsics]
    a, b = fit.images
    err = {"f1": 100 * (a.focal_px / true_f[0] - 1), "f2": 100 * (b.focal_px / true_f[1] - 1),
           "ratio": 100 * (b.focal_ratio / (true_f[1] / true_f[0]) - 1),
           "pan": fit.pan_deg - sweep.pairs[0].pan_deg, "tilt": fit.tilt_deg - sweep.pairs[0].tilt_deg}
    se = {"f1": 100 * a.focal_se / a.focal_px, "f2": 100 * b.focal_se / b.focal_px,
          "ratio": 100 * b.focal_ratio_se / b.focal_ratio, "pan": np.degrees(b.pan_se),
          "tilt": np.degrees(b.tilt_se)}
    return err, se


#: the random moves of :func:`pan_monte_carlo` (degrees): |pan| uniform in the range, either way; tilt; first tilt
MC_PAN_DEG, MC_TILT_DEG, MC_FIRST_TILT_DEG = (2.0, 12.0), (-5.0, 5.0), (-10.0, 10.0)


@dataclass
class PanMonteCarlo:
    """What :func:`pan_monte_carlo` measured: ``z`` each parameter's errors in units of their standard errors
    (``K known: pan``, ``K known: tilt``, ``self-calibrated: pan``, ``self-calibrated: tilt``,
    ``self-calibrated: focal``), ``focal_pct`` the self-calibrated focal errors (per cent), ``features`` what matched
    each pair."""

    z: dict = field(default_factory=lambda: {k: [] for k in ("K known: pan", "K known: tilt", "self-calibrated: pan",
                                                             "self-calibrated: tilt", "self-calibrated: focal")})
    focal_pct: list = field(default_factory=list)
    features: list = field(default_factory=list)

    def rms(self) -> dict:
        """RMS of each parameter's ``z``."""
        return {k: float(np.sqrt(np.mean(np.square(v)))) for k, v in self.z.items()}

    def worst(self) -> dict:
        """Largest ``|z|`` of each parameter."""
        return {k: float(np.max(np.abs(v))) for k, v in self.z.items()}


def pan_monte_carlo(photos, moves: int, focal_px: float, rng) -> PanMonteCarlo:
    """Seeded Monte Carlo of ``estimate_rotation``'s default (``lk``) standard errors on renders of real photographs:
    ``moves`` random moves (``MC_PAN_DEG``, ``MC_TILT_DEG``, ``MC_FIRST_TILT_DEG``, drawn in that order from ``rng``),
    both views of move k rendered from ``photos[k % len(photos)]`` (gray (H, W) arrays) by :func:`render_views` at
    ``focal_px``, each fitted with K known and self-calibrated. The check of benchmarks/bench_pan.py and of
    tests/test_features.py (other seeds)."""
    from ..features import estimate_rotation

    out = PanMonteCarlo()
    for k in range(moves):
        pan = rng.uniform(*MC_PAN_DEG) * rng.choice([-1.0, 1.0])
        tilt, t1 = rng.uniform(*MC_TILT_DEG), rng.uniform(*MC_FIRST_TILT_DEG)
        v1, v2, _ = render_views(photos[k % len(photos)], np.radians(pan), np.radians(tilt), focal_px, np.radians(t1))
        for tag, fp in (("K known", focal_px), ("self-calibrated", None)):
            fit = estimate_rotation(v1, v2, focal_px=fp, tilt1=np.radians(t1))
            d = fit.as_dict()
            se = d["standard_errors"]
            out.z[f"{tag}: pan"].append((d["pan_deg"] - pan) / se["pan_deg"])
            out.z[f"{tag}: tilt"].append((d["tilt_deg"] - tilt) / se["tilt_deg"])
            out.features.append(fit.features)
        out.z["self-calibrated: focal"].append((d["focal_px"] - focal_px) / se["focal_px"])
        out.focal_pct.append(100 * (d["focal_px"] - focal_px) / focal_px)
    return out
