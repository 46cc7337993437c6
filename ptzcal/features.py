"""Feature detection and matching with OpenCV, and ``estimate_rotation`` from images or matched points.

This is the only module of ``ptzcal pan`` that touches images; the geometry is in
:mod:`ptzcal.geometry.rotation_fit` and works on matched points alone.

Matching: SIFT (default, ``cv2.SIFT_create``), ORB or AKAZE descriptors; all-pairs descriptor
distances as one matrix product (float L2 for SIFT, Hamming through unpacked bits for the binary
ones), Lowe's ratio test on the two nearest neighbours, and a cross-check (mutual nearest neighbours).

Example
-------
>>> import numpy as np
>>> from ptzcal.features import estimate_rotation
>>> rng = np.random.default_rng(1)
>>> x1 = rng.uniform([0, 0], [640, 480], (100, 2))
>>> fit = estimate_rotation(pts1=x1, pts2=x1, focal_px=600.0, image_size=(640, 480))
>>> abs(fit.pan_deg) < 1e-12, abs(fit.tilt_deg) < 1e-12
(True, True)
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass

import cv2
import numpy as np

from .errors import DegenerateDataError, EstimationError, InputError, PtzcalWarning
from .geometry.camera import Intrinsics
from .geometry.homography import MIN_FAR_PAIR_MATCHES, MIN_MATCHES, transfer
from .geometry.rotation_fit import (
    MOTIONS,
    RotationFit,
    check_center_estimable,
    distorted_pixels,
    fit_rotation,
    fit_rotations,
    pairwise_consistency,
    resolve_intrinsics,
)
from .geometry.rotation_fit import SYSTEMATIC_PX as _FIT_FLOOR_PX  # of matches whose refinement gives no floor
from .geometry.validate import as_choice, as_count, as_finite, as_image_size, as_positive
from .io.images import read_image

FEATURES = ("sift", "orb", "akaze")
#: what ``estimate_rotation(features=...)`` and ``pan --features`` take: ``lk`` (the default) is the coarse-to-fine
#: pipeline of :mod:`ptzcal.matching` (ORB at 640 px, then Lucas-Kanade at full resolution; full-resolution SIFT when
#: the coarse step finds too little), the others a detector at full resolution
MATCHERS = ("lk", *FEATURES)
#: default caps on the number of keypoints per image (the matching is quadratic in it)
MAX_FEATURES = {"sift": 8000, "orb": 5000, "akaze": 5000}
FAST_MAX_SIDE = 800          # --fast: detect on images downscaled so that the longer side is at most this
FAST_MAX_FEATURES = 2000
#: OpenCV's SIFT (firstOctave = -1) detects on the image upsampled 2x and halves the positions, but the
#: upsampling puts source pixel u at 2u + 0.5, so every keypoint comes out at u + 0.25 (and v + 0.25).
#: Measured: keypoints of a mirrored image, mapped back, differ by 0.50 px from the direct ones
#: (tests/test_features.py). A common offset in both images acts as a principal point 0.25 px off and
#: biases the self-calibrated focal length, so ptzcal removes it.
SIFT_OFFSET_PX = 0.25


@dataclass
class Features:
    """Keypoint positions (N, 2) in full-resolution pixels and their descriptors (N, D)."""

    points: np.ndarray
    descriptors: np.ndarray | None
    binary: bool


@dataclass
class MatchedPairs:
    """Matched pixels of image pairs and what they are.

    ``pairs``: ``(i, j, pts_i (N, 2), pts_j (N, 2))`` full-resolution pixels; ``features``: what matched them (the
    detector's name, ``lk``, or ``lk (full-resolution SIFT for ...)``; None for matches given as points);
    ``fell_back``: the pairs (their names) the coarse-to-fine step left to SIFT; ``systematic_px``: the RMS (px) of
    the smooth systematic error assumed in the matches, the floor of a rotation fit's standard errors
    (:func:`ptzcal.geometry.rotation_fit.systematic_covariance`), the largest of the pairs' floors, each set by the
    refinement that produced the pair (:class:`ptzcal.matching.Correspondences`: the debiased Lucas-Kanade pass's
    :func:`ptzcal.matching.systematic_px`) or, for detector matches and the plain passes, the fit's own
    ``SYSTEMATIC_PX``."""

    pairs: list
    features: str | None
    fell_back: list
    systematic_px: float



def _detector(method: str, max_features: int):
    if method == "sift":
        return cv2.SIFT_create(nfeatures=max_features)
    if method == "orb":
        return cv2.ORB_create(nfeatures=max_features)
    if method == "akaze":
        # OpenCV 5 moved AKAZE to the contrib module xfeatures2d
        make = getattr(cv2, "AKAZE_create", None) or cv2.xfeatures2d.AKAZE_create
        return make()
    raise InputError(f"features must be one of {', '.join(FEATURES)}, got {method!r}")


def detect(image: np.ndarray, method: str = "sift", max_features: int | None = None, fast: bool = False,
           name: str = "image") -> Features:
    """Detect and describe keypoints of a grayscale uint8 image (H, W).

    ``fast``: detect on a copy downscaled so its longer side is at most 800 px, with at most 2000
    keypoints, and scale the positions back to full-resolution pixels (``x_full = (x + 0.5) s - 0.5``).
    """
    as_choice(method, FEATURES, "features")
    if max_features is not None:
        max_features = as_count(max_features, "max_features")
    image = np.asarray(image) if isinstance(image, np.ndarray) else image
    if not isinstance(image, np.ndarray) or image.ndim != 2 or image.dtype != np.uint8 or min(image.shape) < 1:
        what = f"{image.dtype} {image.shape}" if isinstance(image, np.ndarray) else type(image).__name__
        raise InputError(f"feature detection needs a gray uint8 image (H, W), got {what}", source=name)
    cap = max_features or (FAST_MAX_FEATURES if fast else MAX_FEATURES[method])
    img, s = image, 1.0
    if fast and max(image.shape[:2]) > FAST_MAX_SIDE:
        s = max(image.shape[:2]) / FAST_MAX_SIDE
        img = cv2.resize(image, (round(image.shape[1] / s), round(image.shape[0] / s)), interpolation=cv2.INTER_AREA)
        s = image.shape[1] / img.shape[1]
    try:
        kps, desc = _detector(method, cap).detectAndCompute(img, None)
    except cv2.error as exc:  # e.g. AKAZE on an image a few pixels wide
        raise DegenerateDataError(f"no features found ({method} on a {image.shape[1]}x{image.shape[0]} image: "
                                  f"{str(exc).strip().splitlines()[-1]})", source=name) from None
    if len(kps) > cap:  # AKAZE has no cap of its own: keep the strongest responses
        order = np.argsort([-k.response for k in kps])[:cap]
        kps, desc = [kps[i] for i in order], desc[order]
    if not kps or desc is None:
        raise DegenerateDataError("no features found: the image is blank or featureless", source=name)
    pts = cv2.KeyPoint_convert(kps).astype(np.float64)
    if method == "sift":
        pts -= SIFT_OFFSET_PX  # OpenCV's SIFT reports positions 0.25 px too far right and down (see SIFT_OFFSET_PX)
    pts = (pts + 0.5) * s - 0.5
    return Features(pts, desc, binary=desc.dtype == np.uint8)


def match(f1: Features, f2: Features, ratio: float = 0.8, block: int = 2048) -> tuple[np.ndarray, np.ndarray]:
    """Ratio-test + cross-checked matches; returns matched pixels ``(pts1, pts2)``, each (M, 2).

    Distances of all descriptor pairs come from one matrix product: ``|a - b|^2 = |a|^2 + |b|^2 - 2 a.b``
    for float descriptors, ``hamming = |a| + |b| - 2 a.b`` on unpacked bits for binary ones, computed
    ``block`` rows of image 1 at a time (64 MB for 8000 keypoints in image 2). A match (i, j) needs
    ``d(i, j) < ratio * d(i, second best)`` (Lowe) and i to be the nearest feature of j (cross-check).
    """
    if not (isinstance(f1, Features) and isinstance(f2, Features)):
        raise InputError(f"match needs two Features, got {type(f1).__name__} and {type(f2).__name__}")
    ratio = as_positive(ratio, "ratio")
    if ratio > 1:
        raise InputError(f"ratio must be in (0, 1], got {ratio}")
    block = as_count(block, "block")
    a, b = f1.descriptors, f2.descriptors
    for k, (f, d) in enumerate(((f1, a), (f2, b))):
        ok = isinstance(d, np.ndarray) and d.ndim == 2 and d.dtype.kind in "uf" and \
            isinstance(f.points, np.ndarray) and f.points.shape == (len(d), 2)
        if not ok:
            raise InputError(f"features {k + 1} need descriptors (N, D) and points (N, 2), got "
                             f"{getattr(d, 'shape', type(d).__name__)} and {getattr(f.points, 'shape', '?')}")
    if a.shape[1] != b.shape[1] or f1.binary != f2.binary:
        raise InputError(f"the two feature sets come from different detectors: descriptors {a.dtype} x {a.shape[1]} "
                         f"and {b.dtype} x {b.shape[1]}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise InputError("descriptors must be finite")
    if len(a) < 2 or len(b) < 2:
        return np.zeros((0, 2)), np.zeros((0, 2))
    if f1.binary:
        a = np.unpackbits(a, axis=1).astype(np.float32)
        b = np.unpackbits(b, axis=1).astype(np.float32)
        na, nb = a.sum(1), b.sum(1)
        r2 = ratio                                                    # Hamming distances: compare directly
    else:
        a = a.astype(np.float32)
        b = b.astype(np.float32)
        na, nb = (a * a).sum(1), (b * b).sum(1)
        r2 = ratio * ratio                                            # ratio test on squared distances
    # distances straight out of one product: [a, |a|^2, 1] . [-2 b, 1, |b|^2] = |a|^2 + |b|^2 - 2 a.b
    one_a, one_b = np.ones((len(a), 1), np.float32), np.ones((len(b), 1), np.float32)
    a = np.hstack([a, na[:, None], one_a])
    b = np.hstack([-2.0 * b, one_b, nb[:, None]])
    n = len(a)
    best = np.empty(n, np.intp)
    d1 = np.empty(n, np.float32)
    d2 = np.empty(n, np.float32)
    col_min = np.full(len(b), np.inf, np.float32)                     # best distance of each feature of image 2
    for s in range(0, n, block):
        d = a[s:s + block] @ b.T
        rows = np.arange(len(d))
        k = np.argmin(d, axis=1)
        best[s:s + len(d)] = k
        d1[s:s + len(d)] = d[rows, k]
        np.minimum(col_min, d.min(axis=0), out=col_min)
        d[rows, k] = np.inf
        d2[s:s + len(d)] = d.min(axis=1)                              # second-nearest distance
    # cross-check without a column argmin (5x slower than the row one): row i is the best of its column
    mutual = d1 <= col_min[best]
    idx = np.flatnonzero((np.maximum(d1, 0) < r2 * np.maximum(d2, 0)) & mutual)
    _, first = np.unique(best[idx], return_index=True)                # an exact tie: one match per feature
    idx = np.sort(idx[first])
    return f1.points[idx], f2.points[best[idx]]


def _as_image(img, k: int):
    if isinstance(img, (str, os.PathLike)):
        return read_image(img), os.fspath(img)
    name = f"image {k + 1}"
    if isinstance(img, np.ndarray) and img.dtype == np.uint8:
        arr = img
    else:
        arr = as_finite(img, name)  # strings, None, complex, NaN refused
        if isinstance(img, np.ndarray) and img.dtype == bool:
            arr = arr * 255.0
    if arr.ndim == 3 and arr.shape[2] == 1:
        arr = arr[:, :, 0]
    if arr.ndim not in (2, 3) or arr.size == 0 or (arr.ndim == 3 and arr.shape[2] not in (3, 4)):
        raise InputError(f"{name} must be a non-empty (H, W), (H, W, 3) or (H, W, 4) array, got shape {arr.shape}")
    if arr.dtype != np.uint8:
        arr = np.clip(np.rint(arr), 0, 255).astype(np.uint8)
    if arr.ndim == 3:
        arr = cv2.cvtColor(np.ascontiguousarray(arr), cv2.COLOR_BGR2GRAY if arr.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
    return arr, name


def estimate_rotation(*images, pts1=None, pts2=None, intrinsics: Intrinsics | None = None,
                      focal_px: float | None = None, motion: str = "pan-tilt", tilt1: float = 0.0,
                      estimate_center: bool = False, features: str | None = None, fast: bool = False,
                      max_features: int | None = None, ratio: float = 0.8, image_size=None,
                      consistency: bool = True) -> RotationFit:
    """Rotation of a camera turning about its centre between two or more images (radians inside).

    ``images``: arrays (gray or BGR) or paths; or give matched pixels ``pts1``, ``pts2`` (N, 2) instead.
    Intrinsics: ``intrinsics`` (known K), or ``focal_px`` (square pixels, principal point at the image
    centre), or neither (the focal length is estimated): decided once, by
    :func:`ptzcal.geometry.rotation_fit.resolve_intrinsics`. ``motion``: ``pan`` / ``pan-tilt`` / ``full``;
    ``tilt1``: absolute tilt (radians) of the first image. With 3+ images every image is fitted
    relative to the first in one least-squares problem, and ``consistency`` compares the
    independent 1-3 fit with the composition of 1-2 and 2-3 (consecutive triples).

    Steps: read the images (one size), match every pair (or take ``pts1``, ``pts2``), resolve the
    intrinsics, fit (:func:`ptzcal.geometry.rotation_fit.fit_rotations`), check the consistency.

    ``features`` (``MATCHERS``): ``lk`` (the default) matches coarse to fine (:mod:`ptzcal.matching`; SIFT at full
    resolution for a pair where the coarse step finds too little), ``sift`` / ``orb`` / ``akaze`` detect at full
    resolution (``fast``: on images downscaled to 800 px; ``fast`` alone means ``sift``). ``fit.features`` says
    what matched each pair.

    Returns a :class:`ptzcal.geometry.rotation_fit.RotationFit`; ``fit.pan_deg`` is positive when the
    camera turned right, ``fit.tilt_deg`` when it turned up.

    >>> import numpy as np
    >>> x = np.random.default_rng(0).uniform(0, 500, (50, 2))
    >>> round(estimate_rotation(pts1=x, pts2=x + [0.0, 0.0], focal_px=800, image_size=(501, 501)).pan_deg, 9)
    0.0
    """
    features = _resolve_features(features, fast)
    _check_choices(intrinsics, focal_px, motion, features, ratio)
    if image_size is not None:
        image_size = as_image_size(image_size)
    grays, names = load_images(images)
    if grays:
        size = (grays[0].shape[1], grays[0].shape[0])
        if image_size is not None and tuple(image_size) != size:
            raise InputError(f"image_size is {image_size[0]}x{image_size[1]}, but {names[0]} is {size[0]}x{size[1]}")
        image_size = size
    n_images = 2 if pts1 is not None or pts2 is not None else len(grays)
    if estimate_center:  # refuse before detecting anything
        check_center_estimable(n_images, motion, names[0] if len(grays) == 2 or pts1 is not None and names else None)
    if pts1 is not None or pts2 is not None:
        matched = MatchedPairs(_pairs_from_points(pts1, pts2, grays), None, [], _FIT_FLOOR_PX)
    else:
        matched = match_images(grays, names, features, max_features, fast, ratio)
    pairs, floor_px = matched.pairs, matched.systematic_px
    if image_size is None:
        if intrinsics is None or intrinsics.image_size is None:
            raise InputError("image_size (width, height) is needed for matched points without images")
        image_size = intrinsics.image_size
    intrinsics, estimate_focal = resolve_intrinsics(intrinsics, focal_px, image_size)
    source = names[0] if n_images == 2 and names else None
    fit = fit_rotations(pairs, n_images, intrinsics, motion=motion, tilt1=tilt1, estimate_focal=estimate_focal,
                        estimate_center=estimate_center, systematic_px=floor_px, source=source)
    if consistency and n_images > 2:
        _add_consistency(fit, pairs, names, intrinsics, estimate_focal, motion, tilt1, floor_px)
    fit.features = matched.features
    return fit


def _resolve_features(features, fast: bool) -> str:
    """The default matcher: ``lk``, or ``sift`` with ``fast`` (the 800 px SIFT of earlier versions); ``lk`` has no
    fast variant (its coarse step already runs at reduced resolution)."""
    if features is None:
        return "sift" if fast else "lk"
    if features == "lk" and fast:
        raise InputError("fast applies to the full-resolution detectors (sift, orb, akaze); the lk pipeline already "
                         "detects at reduced resolution")
    return features


def _check_choices(intrinsics, focal_px, motion, features, ratio) -> None:
    """Refuse wrong arguments before any image is read."""
    if intrinsics is not None and focal_px is not None:
        raise InputError("give either intrinsics or focal_px, not both")
    if intrinsics is not None and not isinstance(intrinsics, Intrinsics):
        raise InputError(f"intrinsics must be an Intrinsics, got {type(intrinsics).__name__}")
    if focal_px is not None:
        as_positive(focal_px, "focal_px", "pixels")
    as_choice(motion, MOTIONS, "motion")
    as_choice(features, MATCHERS, "features")
    if as_positive(ratio, "ratio") > 1:
        raise InputError(f"ratio must be in (0, 1], got {ratio}")


def load_images(images) -> tuple[list[np.ndarray], list[str]]:
    """Gray uint8 arrays and names (file names, or "image k") of arrays or paths, all of one size."""
    grays, names = [], []
    for k, img in enumerate(images):
        g, name = _as_image(img, k)
        grays.append(g)
        names.append(name)
    if len({g.shape for g in grays}) > 1:
        desc = ", ".join(f"{n} is {g.shape[1]}x{g.shape[0]}" for n, g in zip(names, grays, strict=True))
        raise InputError(f"images must all have the same size: {desc}")
    return grays, names


def _pairs_from_points(pts1, pts2, grays) -> list:
    if pts1 is None or pts2 is None:
        raise InputError("give both pts1 and pts2")
    if len(grays) > 2:
        raise InputError("matched points describe one pair: give at most two images with pts1, pts2")
    return [(0, 1, pts1, pts2)]


def match_images(grays, names, features: str = "sift", max_features: int | None = None, fast: bool = False,
                 ratio: float = 0.8, threads: int = 2) -> MatchedPairs:
    """Matched pixels ``(i, j, pts_i, pts_j)`` of every consecutive pair, and of pairs further apart that match well,
    with what matched them and the floor of their standard errors (:class:`MatchedPairs`).

    A consecutive pair with fewer than ``MIN_MATCHES`` matches is refused (EstimationError naming the images);
    a pair further apart joins only with at least ``4 MIN_MATCHES`` matches (the images may not overlap).
    ``features="lk"``: coarse-to-fine (:func:`ptzcal.matching.match_images`), SIFT for the pairs it cannot do (their
    names in ``fell_back``). ``threads``: images detected at once (1 in a fleet worker, whose neighbours use the
    other cores).
    """
    if len(grays) < 2:
        raise InputError(f"need at least two images (or pts1 and pts2), got {len(grays)}")
    if features == "lk":
        return _match_coarse_to_fine(grays, names, max_features, ratio)
    from .matching import pairs_of

    feats = detect_all(grays, names, features, max_features, fast, threads)
    pairs = pairs_of(names, lambda i, j: match(feats[i], feats[j], ratio), MIN_MATCHES, MIN_FAR_PAIR_MATCHES)
    return MatchedPairs(pairs, features, [], _FIT_FLOOR_PX)


def _match_coarse_to_fine(grays, names, max_features, ratio) -> MatchedPairs:
    """Coarse-to-fine pairs, full-resolution SIFT (detected once per image) for the pairs the coarse step cannot
    do."""
    from .matching import match_images as coarse_to_fine

    _check_detection_memory(grays, names, "lk", False)
    sift: dict[int, Features] = {}

    def fallback(i, j):
        _check_detection_memory([grays[i], grays[j]], [names[i], names[j]], "sift", False)
        for k in (i, j):
            if k not in sift:
                sift[k] = detect(grays[k], "sift", max_features, False, names[k])
        return match(sift[i], sift[j], ratio)

    pairs, fell_back, floors = coarse_to_fine(grays, names, fallback, MIN_MATCHES, MIN_FAR_PAIR_MATCHES)
    how = f"lk (full-resolution SIFT for {'; '.join(fell_back)})" if fell_back else "lk"
    floor_px = max(_FIT_FLOOR_PX if f is None else f for f in floors)
    return MatchedPairs(pairs, how, fell_back, floor_px)


def detect_all(grays, names, features: str = "sift", max_features: int | None = None,
               fast: bool = False, threads: int = 2) -> list[Features]:
    """:func:`detect` on every image, ``threads`` at a time: OpenCV releases the GIL, and SIFT's own threading
    keeps only about 1.3 of the 2 cores busy, so two images at once save about a quarter of the time."""
    from .matching import thread_map

    _check_detection_memory(grays, names, features, fast)
    # daemon threads: on ^C / SIGTERM the main thread goes at once, it does not wait for the OpenCV calls to end
    return thread_map(lambda k: detect(grays[k], features, max_features, fast, names[k]), range(len(grays)),
                      workers=max(1, min(threads, len(grays))))


#: peak memory of detection per image pixel, measured on 3200x2400 pairs (docs/reliability.md): SIFT doubles
#: its base image and keeps float32 pyramids (about 196 bytes per pixel); AKAZE about 110; ORB about 13; the
#: coarse-to-fine lk pipeline (ORB at 640 px, warps and Lucas-Kanade pyramids at full resolution) 4.5, measured
#: the same way
DETECT_BYTES_PER_PIXEL = {"sift": 200, "akaze": 120, "orb": 16, "lk": 8}


def _check_detection_memory(grays, names, features, fast) -> None:
    """Refuse before detecting when the two largest images (detected at once) would need more memory than
    is available (reliability, issue 12: a 40-megapixel pair needed 14 GB)."""
    from .io.images import check_memory

    def pixels(g):
        n = g.shape[0] * g.shape[1]
        return min(n, n * (FAST_MAX_SIDE / max(g.shape[:2])) ** 2) if fast else n

    order = sorted(range(len(grays)), key=lambda k: -pixels(grays[k]))[:2]
    need = DETECT_BYTES_PER_PIXEL.get(features, 200) * sum(pixels(grays[k]) for k in order)
    sizes = " and ".join(f"{names[k]} ({grays[k].shape[1]}x{grays[k].shape[0]})" for k in order)
    check_memory(need, f"{features} feature detection on {sizes}",
                 "give --fast (detection on images downscaled to 800 px), --features orb, or smaller images")


def _add_consistency(fit: RotationFit, pairs, names, intrinsics: Intrinsics, estimate_focal: bool, motion: str,
                     tilt1: float, systematic_px: float) -> None:
    """Worst consecutive-triple residual of independent pair fits: R_ac vs R_bc R_ab.

    The check is optional and never undoes the joint fit: a triple whose pair (a, c) the joint fit left out
    (the images do not overlap) is skipped, and so is one whose independent pair fits fail, with a warning
    naming the images.
    """
    by = {(i, j): (p1, p2) for i, j, p1, p2 in pairs}
    joined = {(p.i, p.j) for p in fit.pairs}
    worst, skipped = None, []
    for a in range(len(fit.images) - 2):
        b, c = a + 1, a + 2
        if (a, c) not in joined:
            skipped.append(f"{names[a]} and {names[c]} do not overlap enough")
            continue
        # each pair fit starts from the jointly estimated absolute tilt of its first image
        t = [tilt1 + fit.images[k].tilt for k in (a, b, a)]
        try:
            with warnings.catch_warnings():  # the joint fit has reported the pairs' coverage once
                warnings.simplefilter("ignore", PtzcalWarning)
                fits = [fit_rotation(*by[key], intrinsics, motion=motion, tilt1=tk, estimate_focal=estimate_focal,
                                     systematic_px=systematic_px)
                        for key, tk in zip([(a, b), (b, c), (a, c)], t, strict=True)]
        except (EstimationError, DegenerateDataError) as exc:
            skipped.append(f"the pair fits of {names[a]}, {names[b]} and {names[c]} failed ({exc})")
            continue
        res = pairwise_consistency(*fits)
        if worst is None or res[0] > worst[0]:
            worst = res
    if worst is not None:
        fit.consistency_residual, fit.consistency_se = worst
    for why in skipped:
        warnings.warn(f"no consistency check of images two apart: {why}; the joint fit stands", PtzcalWarning,
                      stacklevel=3)


def residual_vectors(fit: RotationFit, k: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inlier points of pair ``k`` in the images as they are, and their residuals (prediction minus measurement),
    for drawing. With distortion the fit ran on undistorted pixels: points and predictions are distorted back."""
    p = fit.pairs[k]
    x_i, x_j, res = p.inliers_i, p.inliers_j, fit.residuals[k]
    cam = fit.undistorted_with
    if cam is None:
        return x_i, x_j, res
    seen_j = distorted_pixels(cam, x_j)
    return distorted_pixels(cam, x_i), seen_j, distorted_pixels(cam, x_j + res) - seen_j


__all__ = ["FEATURES", "MATCHERS", "Features", "MatchedPairs", "detect", "detect_all", "estimate_rotation",
           "load_images", "match", "match_images", "residual_vectors", "transfer"]
