"""Zoom-aware ``ptzcal pan``: the rotation between images whose zoom differs, and a focal length per image.

Pipeline: features and matches of every pair of images (:mod:`ptzcal.features`), each image's intrinsics
(principal point, distortion, and the focal length when known) from :func:`per_image_intrinsics`, the matched
pixels undistorted to ideal pinhole pixels, then :func:`ptzcal.geometry.zoom_pair.fit_zoom_rotations`
(closed-form focal lengths from each pair's homography, least squares of the symmetric transfer error,
standard errors). :func:`zoom_hint` tells a failed single-focal fit whether a focal length per image fits.

Example
-------
>>> import numpy as np
>>> from ptzcal.geometry.rotations import relative_rotation
>>> from ptzcal.geometry.rotation_fit import transfer
>>> K1, K2 = (np.array([[f, 0, 319.5], [0, f, 239.5], [0, 0, 1]]) for f in (500.0, 900.0))
>>> x1 = np.random.default_rng(0).uniform([100, 80], [540, 400], (200, 2))
>>> x2 = transfer(K2 @ relative_rotation(0, 0, np.radians(4), np.radians(2)) @ np.linalg.inv(K1), x1)
>>> fit = estimate_zoom_rotation(pts1=x1, pts2=x2, image_size=(640, 480))
>>> [round(float(f), 3) for f in fit.focals_px], round(fit.pan_deg, 6)
([500.0, 900.0], 4.0)
"""

from __future__ import annotations

import os

import numpy as np

from .errors import EstimationError, InputError, PtzcalError, PtzcalWarning
from .geometry.camera import Intrinsics
from .geometry.homography import MIN_FAR_PAIR_MATCHES
from .geometry.rotation_fit import MIN_MATCHES
from .geometry.validate import as_choice, as_image_size
from .geometry.zoom_pair import MOTIONS, ZoomRotationFit, fit_zoom_rotations, undistort_to_pinhole

#: RMS (px) of the smooth systematic error field assumed in Lucas-Kanade correspondences of a zoomed pair (the
#: floor of the standard errors, :func:`ptzcal.geometry.rotation_fit.systematic_covariance`), calibrated by Monte
#: Carlo on the rendered real photographs of benchmarks/bench_zoom_pair.py: with 0.001 px the focal lengths' scatter
#: at 10x was 1.34 times their standard errors (30 trials, renders without a lens PSF); on the renders with the PSF
#: and the dense corners, 0.90 at 10x-15x (where the cluster-robust raise, not this floor, sets the SE) and 0.77 at
#: 2x-3x (20 trials each; without the floor 0.99 and 0.97: it is a margin for real images, docs/pan.md)
LK_SYSTEMATIC_PX = 0.002
#: Shi-Tomasi corners of the zoomed-in image tracked by Lucas-Kanade (:func:`refine_pair`): at most this many, at
#: least this many pixels apart, detected on the image downscaled to at most this side: the single-focal pan's
#: (700-1700 corners on a 960x720 frame). Denser corners (6000, 8 px apart at full resolution: 1100-3900) were
#: measured on bench_zoom_pair's Monte Carlo at 10x-15x (30 trials, seed 777): on lens-blurred renders the focal
#: scatter fell 10-13 % (sf-pair 0.262 -> 0.235 %, panorama-outdoor1 0.323 -> 0.280 %), on renders that alias it
#: rose (0.201 -> 0.231 %, and 0.52 -> 0.89 % with its SEs 2.4x too small on panorama-outdoor1, whose siding adds
#: corners with a shared bias): the errors are regional, more corners in a biased region weigh it more. Not used
ZOOM_CORNERS, ZOOM_MIN_DISTANCE_PX, ZOOM_CORNER_SIDE = 2000, 12.0, 640
#: a single-focal failure is blamed on the zoom when the two focal lengths differ by more than this fraction
ZOOM_HINT_MIN_RATIO = 0.01


def per_image_intrinsics(n_images: int, image_size, intrinsics=None, model=None, zooms=None,
                         zoom_changed: bool = True, extrapolate: bool = False) -> tuple[list[Intrinsics], bool]:
    """Each image's intrinsics and whether their focal lengths are known.

    - ``model`` (a :class:`ptzcal.model.PTZModel` with a zoom table) and ``zooms`` (one zoom reading per image):
      the model at each reading (principal point, distortion, focal length). The focal lengths are known
      unless ``zoom_changed`` (then they are estimated, starting from the closed form; the distortion is
      removed with the model's focal length at that zoom).
    - ``intrinsics`` (one :class:`Intrinsics`): its principal point for every image; the focal lengths are
      estimated. Its distortion belongs to one zoom: refused (InputError) when the zoom changed.
    - neither: principal point at the image centre, no distortion, focal lengths estimated.
    """
    w, h = as_image_size(image_size)
    if model is not None:
        zooms = np.asarray(zooms if zooms is not None else [], dtype=np.float64).ravel()
        if zooms.size != n_images:
            raise InputError(f"give one zoom reading per image: {n_images} images, {zooms.size} zoom values (--zoom "
                             "Z1,Z2,...)")
        cams = [model.intrinsics_at(float(z), extrapolate=extrapolate) for z in zooms]
        for z, k in zip(zooms, cams, strict=True):
            if k.image_size is not None and k.image_size != (w, h):
                raise InputError(f"the model is for {k.image_size[0]}x{k.image_size[1]} images, the images are "
                                 f"{w}x{h} (zoom {z:g})", source=model.source)
        return cams, not zoom_changed
    if intrinsics is not None:
        if any(c != 0 for c in intrinsics.distortion):
            raise InputError("the intrinsics' distortion belongs to one zoom and the zoom changed between the images: "
                             "give a model file with a zoom table and the zoom readings (--zoom Z1,Z2,...), or "
                             "undistorted images", source=getattr(intrinsics, "source", None))
        return [intrinsics.replace(image_width=w, image_height=h)] * n_images, False
    return [Intrinsics.from_focal(float(max(w, h)), w, h)] * n_images, False


def _load(images):
    """Gray uint8 arrays and names of images given as paths or arrays (gray or BGR)."""
    import cv2

    from .io.images import read_image

    grays, names = [], []
    for k, img in enumerate(images):
        if isinstance(img, (str, os.PathLike)):
            grays.append(read_image(img))
            names.append(os.fspath(img))
            continue
        arr = np.asarray(img)
        if arr.dtype != np.uint8 or arr.ndim not in (2, 3) or (arr.ndim == 3 and arr.shape[2] not in (3, 4)):
            raise InputError(f"image {k + 1} must be a path or a uint8 (H, W) / (H, W, 3) array, got "
                             f"{arr.dtype} {arr.shape}")
        grays.append(cv2.cvtColor(arr, cv2.COLOR_BGR2GRAY if arr.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
                     if arr.ndim == 3 else arr)
        names.append(f"image {k + 1}")
    sizes = {g.shape for g in grays}
    if len(sizes) > 1:
        raise InputError("images must all have the same size: " + ", ".join(
            f"{n} is {g.shape[1]}x{g.shape[0]}" for n, g in zip(names, grays, strict=True)))
    return grays, names


def match_all(grays, names, features="sift", max_features=None, fast=False, ratio=0.8) -> list[tuple]:
    """Matched pixels ``(i, j, pts_i, pts_j)`` of consecutive images and of other pairs that match well."""
    from .features import detect, match
    from .matching import pairs_of

    feats = [detect(g, features, max_features, fast, n) for g, n in zip(grays, names, strict=True)]
    return pairs_of(names, lambda i, j: match(feats[i], feats[j], ratio), MIN_MATCHES, MIN_FAR_PAIR_MATCHES)


def coarse_pairs(grays, names, max_features=None, ratio=0.8) -> tuple[list, list]:
    """The matches that give each pair's homography (and its parallax check) in the lk pipeline: ORB at reduced
    resolution (:func:`ptzcal.matching.coarse_homography`; all its matches, the parallax check needs the ones that
    do not fit), full-resolution SIFT for a consecutive pair it cannot do. Returns ``(pairs, names of the pairs
    that used SIFT)``."""
    from .features import detect, match
    from .matching import coarse_homography, pair_name, pairs_of

    feats: dict = {}
    fell_back: list[str] = []

    def matcher(i, j):
        H, p1, p2, _ = coarse_homography(grays[i], grays[j])
        if H is not None:
            return p1, p2
        if j != i + 1:  # images further apart may not overlap: no fallback for them
            return None
        for k in (i, j):
            if k not in feats:
                feats[k] = detect(grays[k], "sift", max_features, False, names[k])
        fell_back.append(pair_name(names, i, j))
        return match(feats[i], feats[j], ratio)

    return pairs_of(names, matcher, MIN_MATCHES, MIN_FAR_PAIR_MATCHES), fell_back


def pinhole_image(gray: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    """``gray`` resampled (``cv2.remap``, bicubic) to the ideal pinhole image of the same K: the pixel ``x`` of the
    result shows what :func:`ptzcal.geometry.zoom_pair.undistort_to_pinhole` maps to ``x``. The image itself when
    the intrinsics carry no distortion."""
    if not any(c != 0 for c in intrinsics.distortion):
        return gray
    import cv2

    h, w = gray.shape[:2]
    mx, my = cv2.initUndistortRectifyMap(intrinsics.K, np.asarray(intrinsics.distortion, dtype=np.float64), None,
                                         intrinsics.K, (w, h), cv2.CV_32FC1)
    return cv2.remap(gray, mx, my, cv2.INTER_CUBIC, borderMode=cv2.BORDER_REPLICATE)


def refine_pair(gray_i: np.ndarray, gray_j: np.ndarray, ideal_i, ideal_j, center_i, center_j, source=None):
    """Lucas-Kanade correspondences of a pair whose zoom differs, predicted by the homography of its detector matches.

    ``gray_i``, ``gray_j``: pinhole images (:func:`pinhole_image`); ``ideal_i``, ``ideal_j`` (N, 2): their
    detector matches in ideal pixels; ``center_i``, ``center_j``: principal points. The homography and the parallax
    check (the camera moved) come from the detector matches
    (:func:`ptzcal.geometry.zoom_pair.zoom_homography`); then the corners of the zoomed-in image are tracked
    (``ZOOM_CORNERS`` of them, ``ZOOM_MIN_DISTANCE_PX`` apart) into the zoomed-out one warped onto it by that
    homography (:func:`ptzcal.matching.refine_correspondences`:
    the warp absorbs the zoom, the rotation and the perspective, and it enlarges the zoomed-out image, so nothing
    is aliased; every corner of the zoomed-in image lies in the other). Returns ``(pts_i, pts_j, noise)`` with
    ``noise`` the variance shares (0 for the image whose corners are exact whole pixels), or None when fewer than
    ``ptzcal.matching.MIN_FINE_MATCHES`` corners are tracked.
    """
    from .geometry.zoom_pair import magnification, zoom_homography
    from .matching import MIN_FINE_MATCHES, corners_for_tracking, refine_correspondences

    def corners(gray):
        return corners_for_tracking(gray, ZOOM_CORNERS, ZOOM_CORNER_SIDE, ZOOM_MIN_DISTANCE_PX)

    H, _ = zoom_homography(ideal_i, ideal_j, center_i, center_j, source)
    if magnification(H, center_i) > 1.0:            # image j is the zoomed-in one: its corners
        xj, xi, _, _ = refine_correspondences(gray_j, gray_i, np.linalg.inv(H), corners(gray_j))
        noise = (1.0, 0.0)
    else:
        xi, xj, _, _ = refine_correspondences(gray_i, gray_j, H, corners(gray_i))
        noise = (0.0, 1.0)
    if len(xi) < MIN_FINE_MATCHES:
        return None
    return xi, xj, noise


def _refine_all(grays, cams, ideal, names):
    """:func:`refine_pair` for every pair (detector matches kept, equal noise, where it tracks too few corners):
    ``(pairs, noise, features)`` with ``features`` ``lk`` or ``lk (SIFT for ...)``."""
    from .matching import pair_name

    pinhole = [pinhole_image(g, k) for g, k in zip(grays, cams, strict=True)]
    pairs, noise, kept = [], [], []
    for i, j, p1, p2 in ideal:
        where = pair_name(names, i, j)
        fine = refine_pair(pinhole[i], pinhole[j], p1, p2, (cams[i].ox, cams[i].oy), (cams[j].ox, cams[j].oy),
                           where)
        if fine is None:
            pairs.append((i, j, p1, p2))
            noise.append((1.0, 1.0))
            kept.append(where)
        else:
            pairs.append((i, j, fine[0], fine[1]))
            noise.append(fine[2])
    return pairs, noise, "lk" if not kept else f"lk (detector matches for {'; '.join(kept)})"


def estimate_zoom_rotation(*images, pts1=None, pts2=None, intrinsics: Intrinsics | None = None, model=None,
                           zooms=None, zoom_changed: bool = True, motion: str = "pan-tilt", tilt1: float = 0.0,
                           features: str | None = None, fast: bool = False, max_features: int | None = None,
                           ratio: float = 0.8, image_size=None, extrapolate: bool = False) -> ZoomRotationFit:
    """Rotation of a turning, zooming camera between two or more images, with a focal length per image.

    ``images``: paths or arrays; or matched pixels ``pts1``, ``pts2`` (N, 2) of one pair with ``image_size``.
    Intrinsics per image: see :func:`per_image_intrinsics` (``model`` + ``zooms``, or ``intrinsics``, or
    neither). ``motion``: ``pan`` / ``pan-tilt`` / ``full``; ``tilt1``: absolute tilt of the first image
    (radians). ``features``: ``lk`` (the default; ``sift`` with ``fast``): ORB matches at reduced resolution
    (:func:`coarse_pairs`, full-resolution SIFT where they do not suffice) for each pair's homography and parallax
    check, then Lucas-Kanade at full resolution (:func:`refine_pair`); ``sift``, ``orb``,
    ``akaze``: the detector's matches. Returns a :class:`ptzcal.geometry.zoom_pair.ZoomRotationFit`
    (``fit.focals_px``, ``fit.pan_deg`` positive when the camera turned right, ``fit.features``).
    """
    from .features import FEATURES, _resolve_features

    as_choice(motion, MOTIONS, "motion")
    features = _resolve_features(features, fast)
    as_choice(features, ("lk", *FEATURES), "features")
    if pts1 is not None or pts2 is not None:
        if pts1 is None or pts2 is None or images:
            raise InputError("give matched points pts1 and pts2 of one pair (and no images), or images")
        if image_size is None:
            raise InputError("image_size (width, height) is needed for matched points without images")
        pairs, n_images, names, grays = [(0, 1, pts1, pts2)], 2, [], None
    else:
        if len(images) < 2:
            raise InputError(f"need at least two images (or pts1 and pts2), got {len(images)}")
        grays, names = _load(images)
        image_size = (grays[0].shape[1], grays[0].shape[0])
        n_images, fell_back = len(grays), []
        if features == "lk":
            pairs, fell_back = coarse_pairs(grays, names, max_features, ratio)
        else:
            pairs = match_all(grays, names, features, max_features, fast, ratio)
    cams, known = per_image_intrinsics(n_images, image_size, intrinsics, model, zooms, zoom_changed, extrapolate)
    ideal = [(i, j, undistort_to_pinhole(cams[i], p1), undistort_to_pinhole(cams[j], p2)) for i, j, p1, p2 in pairs]
    noise, how = None, "matches" if grays is None else features
    if grays is not None and features == "lk":
        ideal, noise, how = _refine_all(grays, cams, ideal, names)
        how += f" (full-resolution SIFT homography for {'; '.join(fell_back)})" if fell_back else ""
    centers = np.array([[k.ox, k.oy] for k in cams])
    source = names[0] if n_images == 2 and names else None
    try:
        fit = fit_zoom_rotations(ideal, n_images, centers, model=motion, tilt1=tilt1,
                                 focals_px=[k.fx for k in cams] if known else None, noise=noise,
                                 systematic_px=LK_SYSTEMATIC_PX if noise is not None else 0.0, source=source)
    except EstimationError as exc:
        _add_distortion_hint(exc, cams)
        raise
    fit.features = how
    return fit


def _add_distortion_hint(exc: EstimationError, cams) -> None:
    """A refusal as "the camera moved" of images taken as free of distortion: name the lens as a possible cause."""
    if "the camera moved" not in exc.reason or any(any(c != 0 for c in k.distortion) for k in cams):
        return
    exc.reason = (f"{exc.reason}; or the lens distorts (no distortion was given, so the images were taken as "
                  "pinhole images): give a model file with the distortion and the zoom readings (--intrinsics MODEL "
                  "--zoom Z1,Z2 --zoom-changed), or undistorted images")
    exc.args = (str(exc),)


def zoom_hint(pts1, pts2, image_size) -> str | None:
    """When a single-focal rotation fit of one pair failed: a sentence saying that two focal lengths fit, or None.

    The zoom-aware fit (a full rotation, so that neither a wrong first tilt nor a roll hides a zoom) must pass
    its own pure-rotation check and give focal lengths that differ by more than ``ZOOM_HINT_MIN_RATIO`` and
    3 standard errors.
    """
    import warnings

    try:
        with warnings.catch_warnings():  # a hint inside another refusal: its own warnings do not apply
            warnings.simplefilter("ignore", PtzcalWarning)
            fit = estimate_zoom_rotation(pts1=pts1, pts2=pts2, image_size=image_size, motion="full")
    except PtzcalError:
        return None
    (a, b) = fit.images[:2]
    diff = abs(b.focal_px - a.focal_px)
    if diff <= ZOOM_HINT_MIN_RATIO * min(a.focal_px, b.focal_px) or diff <= 3 * np.hypot(a.focal_se, b.focal_se):
        return None
    return (f"a focal length per image fits ({a.focal_px:.0f} and {b.focal_px:.0f} px, {fit.rms_px:.2f} px RMS): "
            "the zoom changed between the images; use --zoom-changed")
