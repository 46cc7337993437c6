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
