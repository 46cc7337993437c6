"""Coarse-to-fine correspondences of a camera turning about its centre, and the Lucas-Kanade tracker they share.

``ptzcal pan`` (default ``--features lk``) and ``ptzcal track`` both use this module:

1. **Coarse**: ORB keypoints on images downscaled so that the longer side is at most ``COARSE_MAX_SIDE`` px,
   Hamming nearest neighbours with Lowe's ratio test and a cross-check, and a robust homography
   (``cv2.findHomography``, USAC MAGSAC) in full-resolution pixels (:func:`coarse_homography`).
2. **Fine**: corners of image 1 at full resolution (``cv2.goodFeaturesToTrack``, spread over the frame),
   image 2 warped into image 1's frame by the coarse homography (``W(x) = I2(H x)``), pyramidal Lucas-Kanade
   (``cv2.calcOpticalFlowPyrLK``) from image 1 to W and back (forward-backward check), and the sub-pixel
   match ``x2 = H (x1 + d)`` (:func:`refine_correspondences`). Warping first removes the local scale, shear and
   rotation that a rotation of several degrees gives each LK window: the window then only translates by a
   fraction of a pixel, the case LK solves without bias.

The rotation fit on these correspondences is :func:`ptzcal.geometry.rotation_fit.fit_rotation`;
:func:`match_images` is what :func:`ptzcal.features.estimate_rotation` calls for ``features="lk"``.

Example
-------
>>> import numpy as np
>>> from ptzcal.synth.pair import render_views
>>> rng = np.random.default_rng(0)
>>> img = (rng.random((240, 320)) * 255).astype(np.uint8)
>>> import cv2
>>> img = cv2.GaussianBlur(img, (0, 0), 2.0)
>>> v1, v2, truth = render_views(img, np.radians(3.0), 0.0, 300.0)
>>> m = match_coarse_to_fine(v1, v2)
>>> len(m.pts1) > 50
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import EstimationError

#: coarse step: longest image side (px) the ORB detection runs at, and its keypoint budget
COARSE_MAX_SIDE = 640
COARSE_FEATURES = 1200
COARSE_RATIO = 0.8
#: MAGSAC threshold of the coarse homography, in full-resolution pixels, and at least this many pixels of the
#: downscaled image: ORB places its keypoints to about a pixel of the image it runs on, so a fixed 3 px was a
#: quarter of one at 40 megapixels (downscaled 12x) and rejected most true matches (the pair fell back to SIFT,
#: 9.3 GB); up to 3200 px (5x) the threshold is the 3 px it was
COARSE_THRESHOLD_PX = 3.0
COARSE_THRESHOLD_SMALL_PX = 0.6
#: fewest coarse inliers for the coarse homography to be trusted (below: the caller falls back to SIFT)
MIN_COARSE_INLIERS = 100
#: fine step: corner budget, their spacing (px) and quality (fraction of the best corner's response)
FINE_CORNERS = 2000
FINE_MIN_DISTANCE_PX = 12
FINE_QUALITY = 0.005
#: Lucas-Kanade window (px), pyramid levels and the forward-backward limit (px)
LK_WINDOW = 15
LK_LEVELS = 2
FB_MAX_PX = 0.1
#: refinement passes of the fine step (see refine_correspondences)
LK_PASSES = 3
#: full-resolution passes after the coarse-scale ones (match_coarse_to_fine)
FINE_PASSES = 2
#: fewest fine correspondences accepted (below: the caller falls back to SIFT)
MIN_FINE_MATCHES = 60
#: RMS (px) of the smooth systematic error of the debiased matches (images larger than COARSE_MAX_SIDE, see
#: ``debiased``; raised where the matches' sub-pixel phases agree, ``systematic_px``), the floor of a rotation
#: fit's standard errors
#: (:func:`ptzcal.geometry.rotation_fit.systematic_covariance`; ``Correspondences.systematic_px``). Calibrated
#: on benchmarks/bench_pan.py's 24 random moves (rendered 1280x960 pairs of real photographs, seed 16): RMS
#: error / SE 0.57..0.86 for pan, tilt (K known and self-calibrated) and focal; checked on 16 other moves (seed
#: 2026, tests/test_features.py) 0.58..0.71, on 24 still presets (two frames of one pose, noise and JPEG: two
#: seeds) 0.91 and 0.85, on the rotation sweep (0.1-30 degrees, JPEG, noise) at most 1.8. It was 0.00175 before
#: the debiased pass's warps moved off whole pixels (DEBIAS_SHIFTS_PX), whose errors it had covered on moving pairs
#: (RMS 0.68..0.81 on the same 24) but not on still ones (RMS 1.65); the fit's default 0.01 px (SIFT) gave 0.14..0.3
#: on these debiased matches and no floor 2.4..2.7 (docs/pan.md)
SYSTEMATIC_PX = 0.0015
#: amplitude (px) of the phase bias the debiased pass leaves where the matches' sub-pixel phases agree (systematic_px)
COHERENT_BIAS_PX = 0.03
#: the debiased last pass (refine_correspondences ``debias``): Gaussian blur (px) of both images, the shifts (px,
#: in image 2, per axis) of the two warps whose tracks are averaged (half a pixel apart, so that the warp's phase
#: bias changes sign between them; 0 and 1/2 instead on an axis where that would read image 2 near whole pixels),
#: the resultant length above which the matches' sub-pixel phases count as agreeing (both: _debias_shifts), and its
#: Lucas-Kanade window (px)
DEBIAS_BLUR_PX = 1.0
DEBIAS_SHIFTS_PX = (0.25, 0.75)
DEBIAS_PHASES_AGREE = 0.5
DEBIAS_WINDOW = 21
#: what the crops of the debiased pass keep beyond the window (px): the blur's radius (3 sigma), the sub-pixel
#: reading of image 1 (bicubic, 2) and Lucas-Kanade's at a sub-pixel offset (1), so that no track sees a border
DEBIAS_EXTRA_PX = int(np.ceil(3 * DEBIAS_BLUR_PX)) + 2 + 1


@dataclass
class Correspondences:
    """Matched pixels of a pair: ``pts1``, ``pts2`` (N, 2) full-resolution pixels; ``H`` the homography used to
    predict them (image 1 to image 2); ``coarse_pts1``, ``coarse_pts2`` the coarse matches (M, 2), full-resolution
    pixels, with their MAGSAC inlier mask ``coarse_mask``; ``fb_px`` (N,) forward-backward errors;
    ``systematic_px`` the RMS (px) of the smooth systematic error these matches carry, the floor of a rotation fit's
    standard errors, set by the refinement that produced them: :func:`systematic_px` of ``pts2`` when the last pass
    was the debiased one, None after the plain passes (images of at most ``COARSE_MAX_SIDE`` px, :func:`debiased`:
    the fit's default floor, ``ptzcal.geometry.rotation_fit.SYSTEMATIC_PX``)."""

    pts1: np.ndarray
    pts2: np.ndarray
    H: np.ndarray
    coarse_pts1: np.ndarray
    coarse_pts2: np.ndarray
    coarse_mask: np.ndarray
    fb_px: np.ndarray
    systematic_px: float | None = None


def downscale(gray: np.ndarray, max_side: int = COARSE_MAX_SIDE) -> tuple[np.ndarray, float]:
    """``gray`` resized (INTER_AREA) so that its longer side is at most ``max_side``, and the factor s
    (full-resolution pixel ``x_full = (x + 0.5) s - 0.5``); s = 1 and the image itself when already small."""
    import cv2

    h, w = gray.shape[:2]
    if max(h, w) <= max_side:
        return gray, 1.0
    s = max(h, w) / max_side
    small = cv2.resize(gray, (round(w / s), round(h / s)), interpolation=cv2.INTER_AREA)
    return small, w / small.shape[1]


def orb_features(gray: np.ndarray, max_features: int = COARSE_FEATURES, max_side: int = COARSE_MAX_SIDE):
    """ORB keypoints of ``gray`` at reduced resolution: ``(points (N, 2) full-resolution px, descriptors (N, 32))``."""
    import cv2

    small, s = downscale(gray, max_side)
    kps, desc = cv2.ORB_create(nfeatures=max_features, fastThreshold=10).detectAndCompute(small, None)
    if desc is None or len(kps) < 2:
        return np.zeros((0, 2)), np.zeros((0, 32), np.uint8)
    pts = cv2.KeyPoint_convert(kps).astype(np.float64)
    return (pts + 0.5) * s - 0.5, desc


def thread_map(fn, items, workers: int = 2) -> list:
    """``[fn(item) for item in items]`` on ``workers`` daemon threads, in order; the first exception (in item order)
    is raised. For OpenCV calls, which release the GIL. The calling thread only waits: a signal handler (^C,
    SIGTERM) runs there at once, and the process ends without waiting for an OpenCV call to return. Plain threads
    rather than ``concurrent.futures``: that import (with logging and queue) costs more than the work it spreads on
    a pair."""
    import threading

    items = list(items)
    out: list = [None] * len(items)
    errors: list = [None] * len(items)
    lock = threading.Lock()
    todo = iter(range(len(items)))

    def work():
        while True:
            with lock:
                k = next(todo, None)
            if k is None:
                return
            try:
                out[k] = fn(items[k])
            except BaseException as exc:  # re-raised in the caller's thread, in item order
                errors[k] = exc

    helpers = [threading.Thread(target=work, daemon=True) for _ in range(min(workers, len(items)))]
    for t in helpers:
        t.start()
    for t in helpers:  # interruptible: the signal handlers run in this thread
        t.join()
    for exc in errors:
        if exc is not None:
            raise exc
    return out


def match_binary(desc1: np.ndarray, desc2: np.ndarray, ratio: float = COARSE_RATIO) -> tuple[np.ndarray, np.ndarray]:
    """Indices ``(i1, i2)`` of Hamming nearest neighbours passing Lowe's ratio test (no cross-check: the robust
    homography that follows rejects what is left, and a second brute-force pass would cost as much again)."""
    import cv2

    if len(desc1) < 2 or len(desc2) < 2:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    knn = cv2.BFMatcher(cv2.NORM_HAMMING).knnMatch(desc1, desc2, k=2)
    fwd = np.array([(m[0].trainIdx, m[0].distance, m[1].distance) if len(m) == 2 else (-1, 0, 1) for m in knn])
    i1 = np.flatnonzero((fwd[:, 0] >= 0) & (fwd[:, 1] < ratio * fwd[:, 2]))
    i2 = fwd[i1, 0].astype(np.intp)
    _, first = np.unique(i2, return_index=True)                       # one match per feature of image 2
    i1 = np.sort(i1[first])
    return i1, fwd[i1, 0].astype(np.intp)


def coarse_homography(gray1: np.ndarray, gray2: np.ndarray, max_side: int = COARSE_MAX_SIDE,
                      max_features: int = COARSE_FEATURES):
    """Robust homography (image 1 to image 2, full-resolution pixels) from ORB matches at reduced resolution.

    Returns ``(H or None, pts1 (M, 2), pts2 (M, 2), inlier mask (M,))``; H is None when fewer than
    ``MIN_COARSE_INLIERS`` matches agree on one (the caller then falls back to full-resolution SIFT).
    """
    import cv2

    # OpenCV releases the GIL: both images at once
    (p1, d1), (p2, d2) = thread_map(lambda g: orb_features(g, max_features, max_side), (gray1, gray2))
    i1, i2 = match_binary(d1, d2)
    x1, x2 = p1[i1], p2[i2]
    mask = np.zeros(len(x1), bool)
    if len(x1) < MIN_COARSE_INLIERS:
        return None, x1, x2, mask
    c = np.array([gray1.shape[1] - 1, gray1.shape[0] - 1]) / 2.0
    threshold_px = max(COARSE_THRESHOLD_PX, COARSE_THRESHOLD_SMALL_PX * max(gray1.shape[:2]) / max_side)
    try:
        Hc, m = cv2.findHomography(x1 - c, x2 - c, cv2.USAC_MAGSAC, threshold_px, maxIters=5000, confidence=0.9999)
    except cv2.error:
        return None, x1, x2, mask
    if Hc is None or m is None or not np.all(np.isfinite(Hc)):
        return None, x1, x2, mask
    mask = m.ravel().astype(bool)
    if mask.sum() < MIN_COARSE_INLIERS:
        return None, x1, x2, mask
    T = np.array([[1.0, 0, c[0]], [0, 1, c[1]], [0, 0, 1]])
    H = T @ Hc @ np.linalg.inv(T)
    return H / H[2, 2], x1, x2, mask


def good_corners(gray: np.ndarray, max_corners: int = FINE_CORNERS, min_distance_px: float = FINE_MIN_DISTANCE_PX,
                 quality: float = FINE_QUALITY, mask: np.ndarray | None = None) -> np.ndarray:
    """Shi-Tomasi corners (N, 2) of ``gray`` (integer pixel positions, strongest first)."""
    import cv2

    c = cv2.goodFeaturesToTrack(gray, max_corners, quality, min_distance_px, mask=mask, blockSize=7)
    return np.zeros((0, 2)) if c is None else c.reshape(-1, 2).astype(np.float64)


def lk_track(gray1, gray2, pts1: np.ndarray, guess2: np.ndarray | None = None, levels: int = LK_LEVELS,
             window: int = LK_WINDOW, fb_max_px: float = FB_MAX_PX):
    """Forward-backward checked pyramidal Lucas-Kanade from image 1 to image 2.

    ``gray1``, ``gray2``: uint8 images (OpenCV's Python binding takes no prebuilt pyramid); ``pts1`` (N, 2);
    ``guess2`` (N, 2) predicted positions in image 2 (default ``pts1``). Returns
    ``(pts2 (N, 2), ok (N,), fb_px (N,))`` where ``ok`` marks points tracked both ways whose backward track
    returns within ``fb_max_px`` of ``pts1``.
    """
    import cv2

    p1 = np.ascontiguousarray(pts1, np.float32).reshape(-1, 1, 2)
    if len(p1) == 0:
        return np.zeros((0, 2)), np.zeros(0, bool), np.zeros(0)
    g2 = p1.copy() if guess2 is None else np.ascontiguousarray(guess2, np.float32).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 0.003)
    kw = dict(winSize=(window, window), maxLevel=levels, criteria=crit, flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
    p2, st, _ = cv2.calcOpticalFlowPyrLK(gray1, gray2, p1, g2.copy(), **kw)
    q1, st_b, _ = cv2.calcOpticalFlowPyrLK(gray2, gray1, p2, p1.copy(), **kw)
    fb = np.linalg.norm((q1 - p1).reshape(-1, 2), axis=1).astype(np.float64)
    ok = (st.ravel() == 1) & (st_b.ravel() == 1) & np.isfinite(fb) & (fb <= fb_max_px)
    return p2.reshape(-1, 2).astype(np.float64), ok, fb


def lk_forward(gray1, gray2, pts1: np.ndarray, window: int = LK_WINDOW, levels: int = 0,
               guess2: np.ndarray | None = None):
    """Lucas-Kanade of ``pts1`` (N, 2) from image 1 to image 2 without the backward check (a refinement of an
    already good prediction, ``guess2`` (N, 2) or ``pts1`` itself; ``levels`` 0: full resolution only):
    ``(pts2 (N, 2), ok (N,))``."""
    import cv2

    p1 = np.ascontiguousarray(pts1, np.float32).reshape(-1, 1, 2)
    if len(p1) == 0:
        return np.zeros((0, 2)), np.zeros(0, bool)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 20, 0.001)
    p2 = None if guess2 is None else np.ascontiguousarray(guess2, np.float32).reshape(-1, 1, 2)
    p2, st, _ = cv2.calcOpticalFlowPyrLK(gray1, gray2, p1, p2, winSize=(window, window), maxLevel=levels,
                                         criteria=crit, flags=0 if guess2 is None else cv2.OPTFLOW_USE_INITIAL_FLOW)
    return p2.reshape(-1, 2).astype(np.float64), st.ravel() == 1


def _transfer(H, pts):
    xh = np.concatenate([pts, np.ones((len(pts), 1))], axis=1) @ np.asarray(H, dtype=np.float64).T
    return xh[:, :2] / xh[:, 2:3]


def corners_for_tracking(gray: np.ndarray, max_corners: int = FINE_CORNERS, max_side: int = COARSE_MAX_SIDE,
                         min_distance_px: float = FINE_MIN_DISTANCE_PX) -> np.ndarray:
    """Shi-Tomasi corners of ``gray`` detected at reduced resolution (4x cheaper at 1280x960), spread at least
    ``min_distance_px`` full-resolution pixels apart, returned at whole full-resolution pixels (N, 2): image 1's
    patch is then read without interpolation, and only image 2 is resampled."""
    small, s = downscale(gray, max_side)
    c = good_corners(small, max_corners, max(1.0, min_distance_px / s))
    return np.rint((c + 0.5) * s - 0.5)


def _warp_overlap(gray1, gray2, H, pts1, levels: int, window: int = LK_WINDOW, extra_px: int = 0):
    """Image 2 warped into image 1's frame (``W(x) = I2(H x)``, bicubic) over the bounding box of ``pts1`` only
    (None: the whole frame), and image 1 cropped to it: ``(gray1 crop, W, offset (2,))``, full-frame pixel x at
    ``x - offset`` in both.

    The box keeps ``(window / 2 + 4) 2^levels + extra_px`` pixels around the points (the Lucas-Kanade window, its
    drift and the pyramid's blur; ``extra_px`` for filters applied to the crops) and starts on a multiple of
    ``2^levels``, so that the tracks are those on full frames (to float32 rounding of the coordinates) at the cost
    of the overlap only: 10 % less CPU on the benchmark pairs, more on wider turns.
    """
    import cv2

    h, w = gray1.shape[:2]
    step = 2 ** levels
    pad = (window // 2 + 4) * step + extra_px
    if pts1 is None:  # the whole frame
        lo, hi = np.zeros(2, int), np.array([w, h])
    else:
        lo = np.maximum(np.floor(pts1.min(axis=0)) - pad, 0).astype(int) // step * step
        hi = np.minimum(np.ceil(pts1.max(axis=0)) + pad + 1, [w, h]).astype(int)
    T = np.array([[1.0, 0.0, lo[0]], [0.0, 1.0, lo[1]], [0.0, 0.0, 1.0]])
    warped = cv2.warpPerspective(gray2, np.asarray(H, dtype=np.float64) @ T, (int(hi[0] - lo[0]), int(hi[1] - lo[1])),
                                 flags=cv2.INTER_CUBIC | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REPLICATE)
    return gray1[lo[1]:hi[1], lo[0]:hi[0]], warped, lo.astype(np.float64)


def _track_pass(gray1, gray2, H, x1, fb, levels: int, fb_check: bool, overlap_only: bool, debias: bool):
    """One pass of :func:`refine_correspondences`: image 2 warped by ``H``, ``x1`` (N, 2) tracked into it and
    mapped back, ``x2 = H (x1 + d)``. Returns ``(x2 (N, 2), ok (N,), fb_px (N,))`` (``fb`` kept unless
    ``fb_check``)."""
    box = x1 if overlap_only else None
    if debias:
        x2, ok = _debiased_forward(gray1, gray2, H, x1, box)
        return x2, ok, fb
    sub1, warped, o = _warp_overlap(gray1, gray2, H, box, levels)
    if fb_check:
        xw, ok, fb = lk_track(sub1, warped, x1 - o, levels=levels)
    else:
        xw, ok = lk_forward(sub1, warped, x1 - o, levels=levels)
    return _transfer(H, xw + o), ok, fb


def _debias_shifts(H, x1) -> np.ndarray:
    """The shifts (2, 2: (x, y) px in image 2, one row per warp) of :func:`_debiased_forward`'s two warps for the
    homography ``H`` and image 1's corners ``x1`` (N, 2, whole pixels): per axis ``DEBIAS_SHIFTS_PX`` (1/4, 3/4),
    or (0, 1/2) where the phases ``frac(H x1)`` agree (resultant length of their circular mean ``p`` over
    ``DEBIAS_PHASES_AGREE``) and ``p`` lies within 1/8 of 1/4 or 3/4, which would put a warp within 1/8 px of
    whole pixels. So on a camera that did not move, or drifted by any fraction of a pixel, both warps read image 2
    at least 1/8 px (typically 1/4) from whole pixels on both axes: with the fixed 1/4 and 3/4, a drift of
    (1/4, 1/4) px put the second warp at whole pixels and 0.6 of the homography's error came back. Where the phases
    cycle over the frame (a turn of more than about 0.1 degree) the warps cannot be at whole pixels everywhere and
    the fixed shifts stay. The shifts stay multiples of 1/4: at other ones (1/8, 5/8; 0.1, 0.6) the control tracks'
    even-harmonic bias does not cancel and the smooth error of a 6-degree turn grew from 0.001 to 0.005 px."""
    z = np.mean(np.exp(2j * np.pi * _transfer(H, x1)), axis=0) if len(x1) else np.zeros(2)
    p = np.angle(z) / (2 * np.pi) % 0.5
    near_whole = (np.abs(z) > DEBIAS_PHASES_AGREE) & (np.abs(p - 0.25) < 0.125)
    return np.asarray(DEBIAS_SHIFTS_PX)[:, None] - 0.25 * near_whole


def _debiased_forward(gray1, gray2, H, x1, box):
    """Full-resolution Lucas-Kanade of ``x1`` (N, 2, whole pixels) with most of the interpolation bias removed:
    ``(x2 (N, 2), ok (N,))``.

    Why: a bicubic warp ``W(x) = I2(H x)`` reads image 2 at the sub-pixel phase ``p = frac(H x)``, and the
    interpolated image is shifted by an odd, 1-periodic function of that phase (about ``-0.02 sin(2 pi p)`` px on
    the benchmark's renders). H x1 sweeps the phases slowly over the frame, so the bias is a smooth displacement
    field that does not average down with more corners: it was most of a pair's focal length error (0.01 %;
    docs/pan.md "Accuracy"). So each corner is tracked twice: into ``I2(T_s H x)``, image 2 read s px on
    (:func:`_debias_shifts`: s and s + 1/2 along each axis, so the warp's bias changes sign between the two, and
    Lucas-Kanade's own bilinear reading runs at an offset of s), each track corrected by the same track on image 1
    read s px on, ``I1(T_s x)``, whose exact answer is known (``-s``): what the two kernels do to this texture (and
    identical images give exactly zero). The two matches in image 2 are averaged. Both images are blurred first by
    a Gaussian of ``DEBIAS_BLUR_PX``: the interpolation's errors (and aliasing) sit at the highest frequencies,
    where the blur leaves little weight; the Lucas-Kanade window is ``DEBIAS_WINDOW``.

    The shifts are chosen per pair so that, where the phases of ``H x1`` agree, neither warp reads image 2 at
    whole pixels: the warps are 8-bit, and where ``H`` is within a few thousandths of a pixel of a whole-pixel
    shift (two frames of a camera that did not move, H the previous pass's estimate) such a warp rounds back to
    image 2 itself, Lucas-Kanade sees no displacement, and ``H``'s own error comes back as the answer. Measured:
    a clean 1280x960 render tracked into itself through ``H`` = a shift of 0.004 px gave back 0.6 of it with fixed
    shifts 0 and 1/2; a 960x720 render and the same moved by t0 (noise 2), through ``H`` = that shift plus
    0.002-0.005 px, 0.56-0.60 with fixed 1/4 and 3/4 at t0 = (1/4, 1/4) and (3/4, 3/4), at most 0.11 at t0 = 0,
    (1/4, 1/4), (1/2, 1/2), (3/4, 3/4) with :func:`_debias_shifts` (tests/test_matching.py). On noisy still frames
    the previous pass's error (about 0.002 px, shared by every match) survived that way, invisible in the
    residuals (docs/pan.md).

    On the 16 benchmark pairs (then with shifts 0 and 1/2): focal error RMS 0.075 -> 0.019 px, K-known pan/tilt
    RMS 0.0001 -> 0.00003 degree; 1/4 and 3/4 lowered the focal error further (40 random moves), for two more warps
    of image 2, two of image 1, four tracks (of a 21 px window) and their blurs than one plain pass.
    """
    import cv2

    def blur(g):
        return cv2.GaussianBlur(g, (0, 0), DEBIAS_BLUR_PX)

    shifts = _debias_shifts(H, x1)
    x2 = np.zeros_like(x1)
    ok = np.ones(len(x1), bool)
    sub1 = None
    for s in shifts:
        T = np.array([[1.0, 0.0, s[0]], [0.0, 1.0, s[1]], [0.0, 0.0, 1.0]])
        crop1, warped, o = _warp_overlap(gray1, gray2, T @ H, box, 0, DEBIAS_WINDOW, DEBIAS_EXTRA_PX)
        if sub1 is None:  # the same box, so the same crop of image 1, for every shift
            sub1 = blur(crop1)
        guess = x1 - o - s  # where x1 sits in this warp, to the hundredths of a pixel H turns s px into
        xw, ok_s = lk_forward(sub1, blur(warped), x1 - o, DEBIAS_WINDOW, guess2=guess)
        if np.any(s):  # the same track, from the same start, on image 1 read at T x: its answer is the guess itself
            own = cv2.warpPerspective(crop1, T, crop1.shape[::-1], flags=cv2.INTER_CUBIC | cv2.WARP_INVERSE_MAP,
                                      borderMode=cv2.BORDER_REPLICATE)
            xc, ok_c = lk_forward(sub1, blur(own), x1 - o, DEBIAS_WINDOW, guess2=guess)
            xw, ok_s = xw - (xc - guess), ok_s & ok_c
        x2 += _transfer(T @ H, xw + o)
        ok &= ok_s
    return x2 / len(shifts), ok


def refine_correspondences(gray1: np.ndarray, gray2: np.ndarray, H: np.ndarray, corners1: np.ndarray | None = None,
                           passes: int = LK_PASSES, margin_px: float = LK_WINDOW, levels: int = LK_LEVELS,
                           fb_check: bool = True, overlap_only: bool = False, debias: bool = False):
    """Sub-pixel matches of image 1's corners in image 2, predicted by the homography ``H`` (image 1 to 2).

    Each pass warps image 2 into image 1's frame (``W(x) = I2(H x)``, bicubic; with ``overlap_only`` over the
    corners' bounding box only, :func:`_warp_overlap`), tracks the corners from image 1
    to W by Lucas-Kanade and maps them back, ``x2 = H (x1 + d)``; the next pass predicts with the homography of
    these matches (MAGSAC inliers of the first pass, least squares after). The first pass is pyramidal and
    forward-backward checked (:func:`lk_track`); later passes track the kept corners forward at full resolution
    only. Why several passes: Lucas-Kanade's bilinear interpolation biases a sub-pixel displacement d towards
    whole pixels ("pixel locking", about 0.5 d here); with the coarse prediction d is a smooth field of a few
    tenths of a pixel and that bias does not average out (0.02 px, 1e-3 deg of rotation, after one pass). Each
    pass shrinks the displacement, and so the bias, by about half (its sign alternates); ``LK_PASSES`` = 3
    leaves about 1e-3 px (0.02, 0.007, 0.001 px mean bias measured on a 1280x960 render).
    Corners whose prediction falls within ``margin_px`` of image 2's border are dropped. ``levels``: pyramid levels
    of the first pass (a prediction within a few pixels, as in a video, needs fewer); ``fb_check`` False: no
    backward tracking in the first pass either (the corners were checked already, at a coarser scale);
    ``debias``: the last pass (forward, full resolution) is :func:`_debiased_forward`, which removes most of the
    warp's sub-pixel interpolation bias (the default of ``ptzcal pan``; off for track and zoom pan).
    Returns ``(pts1, pts2, fb_px, H)``; ``fb_px`` is the first pass's forward-backward error (0 unchecked).
    """
    import cv2

    x1 = corners_for_tracking(gray1) if corners1 is None else np.asarray(corners1, dtype=np.float64)
    lim = np.array([gray2.shape[1] - 1 - margin_px, gray2.shape[0] - 1 - margin_px])
    fb = np.zeros(len(x1))
    x2 = x1
    for k in range(passes):
        pred = _transfer(H, x1)
        inside = np.all((pred >= margin_px) & (pred <= lim), axis=1)
        x1, fb = x1[inside], fb[inside]
        if len(x1) == 0:
            x2 = x1
            break
        x2, ok, fb = _track_pass(gray1, gray2, H, x1, fb, levels if k == 0 else 0, k == 0 and fb_check,
                                 overlap_only, debias and k + 1 == passes and not (k == 0 and fb_check))
        x1, x2, fb = x1[ok], x2[ok], fb[ok]
        if k + 1 == passes or len(x1) < MIN_FINE_MATCHES:
            break
        if k == 0 and fb_check:
            Hn, m = cv2.findHomography(x1, x2, cv2.USAC_MAGSAC, 1.0, maxIters=2000, confidence=0.999)
            if Hn is None or m is None or not np.all(np.isfinite(Hn)):
                break
            m = m.ravel().astype(bool)
            x1, x2, fb = x1[m], x2[m], fb[m]
        Hn, _ = cv2.findHomography(x1, x2, 0)
        if Hn is None or not np.all(np.isfinite(Hn)):
            break
        H = Hn / Hn[2, 2]
    return x1, x2, fb, H


def match_coarse_to_fine(gray1: np.ndarray, gray2: np.ndarray, source: str | None = None,
                         strict: bool = False) -> Correspondences | None:
    """Coarse ORB homography, then Lucas-Kanade correspondences at full resolution (module docstring).

    Returns None when the coarse step finds fewer than ``MIN_COARSE_INLIERS`` consistent matches or the fine
    step fewer than ``MIN_FINE_MATCHES`` (the caller falls back to full-resolution SIFT); with ``strict`` it
    raises EstimationError instead.
    """
    H, c1, c2, cmask = coarse_homography(gray1, gray2)
    if H is None:
        if strict:
            raise EstimationError(f"too few coarse matches ({int(cmask.sum())} consistent of {len(c1)})",
                                  source=source)
        return None
    x1, x2, fb, H, debiased_pass = _refine_two_scales(gray1, gray2, H)
    if len(x1) < MIN_FINE_MATCHES:
        if strict:
            raise EstimationError(f"too few Lucas-Kanade correspondences ({len(x1)})", source=source)
        return None
    return Correspondences(x1, x2, H, c1, c2, cmask, fb, systematic_px([x2]) if debiased_pass else None)


def systematic_px(pts2_of_pairs) -> float:
    """The systematic-error floor (px) of debiased matches: ``sqrt(SYSTEMATIC_PX^2 + (COHERENT_BIAS_PX c)^2)``.

    ``c`` is the largest, over the pairs (``pts2_of_pairs``: each pair's matched pixels in its second image, (N, 2))
    and both axes, of ``|mean sin(2 pi frac(x2))|``: how much the sub-pixel phases of the matches agree. The
    debiased pass cancels the warp's phase bias to first order; what is left (a few hundredths of a pixel at a
    given phase) averages out over the frame when the phases of H x1 cycle, but acts as one shift of the whole
    image when they agree, as on a turn of 1 degree or less (c = 0.2 on the rotation sweep's 0.1 and 1 degree
    pans, at most 0.12 and typically 0.02 on turns of 2-15 degrees). Two frames of a camera that did not move have
    their phases agree at 0, where that bias is 0 (c near 0): the constant term covers them (``SYSTEMATIC_PX``).
    Calibrated: RMS error / SE 0.57..0.86 on 40 rendered pairs turning 2-15 degrees, 0.85..0.91 on 48 still
    presets, every error within 1.8 SE on the rotation sweep (0.1-30 degrees, JPEG, noise;
    benchmarks/bench_rotation_sweep.py)."""
    c = 0.0
    for pts in pts2_of_pairs:
        phase = 2 * np.pi * (np.asarray(pts, dtype=np.float64) % 1.0)
        if len(phase):
            c = max(c, float(np.max(np.abs(np.mean(np.sin(phase), axis=0)))))
    return float(np.hypot(SYSTEMATIC_PX, COHERENT_BIAS_PX * c))


def debiased(image_size) -> bool:
    """Whether :func:`match_coarse_to_fine` ends with the debiased pass (:func:`_debiased_forward`) on images of
    ``image_size`` (width, height): images larger than ``COARSE_MAX_SIDE``, the two-scale path. On smaller ones
    (a few hundred corners) it was not better on renders of 240x180 and 640x480 (focal errors up to 3 of its
    standard errors either way), so they keep the plain passes and the fit's default floor."""
    return max(image_size) > COARSE_MAX_SIDE


def _refine_two_scales(gray1, gray2, H):
    """:func:`refine_correspondences` first at the coarse scale (pyramidal, forward-backward checked: the search and
    the outlier rejection, 4x cheaper there), then ``FINE_PASSES`` forward passes at full resolution, the last one
    debiased (:func:`debiased`). Returns ``(pts1, pts2, fb_px, H, whether the last pass was the debiased one)``."""
    small1, s = downscale(gray1)
    if not debiased(gray1.shape[::-1]):  # s = 1: already small
        return *refine_correspondences(gray1, gray2, H, overlap_only=True), False
    small2, _ = downscale(gray2)
    S = np.array([[s, 0.0, 0.5 * s - 0.5], [0.0, s, 0.5 * s - 0.5], [0.0, 0.0, 1.0]])  # small -> full pixels
    Hs = np.linalg.inv(S) @ H @ S
    corners = good_corners(small1, FINE_CORNERS, max(1.0, FINE_MIN_DISTANCE_PX / s))
    y1, _, fb, Hs = refine_correspondences(small1, small2, Hs / Hs[2, 2], corners, passes=2,
                                           margin_px=LK_WINDOW / s, overlap_only=True)
    if len(y1) < MIN_FINE_MATCHES:
        return y1, y1, fb, H, False
    H = S @ Hs @ np.linalg.inv(S)
    x1, x2, _, H = refine_correspondences(gray1, gray2, H / H[2, 2], np.rint((y1 + 0.5) * s - 0.5), passes=FINE_PASSES,
                                          levels=0, fb_check=False, overlap_only=True, debias=True)
    return x1, x2, np.zeros(len(x1)), H, True


def check_coarse_parallax(m: Correspondences, image_size, source: str | None = None) -> None:
    """EstimationError when the coarse matches split into two homographies over the same part of the image.

    The fine correspondences are predicted by one homography, so they cannot show parallax by themselves (Lucas-
    Kanade either follows the predicted layer or loses the corner): the refusal of a moving camera is decided on
    the coarse matches, which no prediction shaped (:func:`ptzcal.geometry.homography.check_parallax`).
    """
    from .geometry.homography import check_parallax

    c = (np.asarray(image_size, dtype=np.float64) - 1) / 2
    check_parallax(m.coarse_pts1, m.coarse_pts2, m.H, m.coarse_mask, c, COARSE_THRESHOLD_PX, source=source)


def pair_name(names, i: int, j: int) -> str:
    """How messages name the pair of images ``(i, j)``: the first image's name when there are only two, else
    ``"NAME_I and NAME_J"``."""
    return names[0] if len(names) == 2 else f"{names[i]} and {names[j]}"


def pairs_of(names, matcher, min_matches: int, extra_min: int) -> list[tuple]:
    """``(i, j, *matches)`` of every consecutive pair of images and of the pairs further apart with at least
    ``extra_min`` matches (the images may not overlap): the pair loop of every matcher (:func:`match_images`,
    :func:`ptzcal.features.match_images`, :func:`ptzcal.zoom_pan.match_all`).

    ``matcher(i, j)`` returns the pair's matches ``(pts_i (N, 2), pts_j (N, 2), ...)``, or None for a pair it cannot
    match. A consecutive pair with fewer than ``min_matches`` (or None) is refused: EstimationError naming the pair
    (:func:`pair_name`).
    """
    pairs = []
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            m = matcher(i, j)
            n = 0 if m is None else len(m[0])
            if j == i + 1 and n < min_matches:
                raise EstimationError(f"too few matches: {n} (need at least {min_matches}): the images do not "
                                      "overlap, or are featureless", source=pair_name(names, i, j))
            if m is not None and (j == i + 1 or n >= extra_min):
                pairs.append((i, j, *m))
    return pairs


def match_images(grays, names, fallback, min_matches: int, extra_min: int):
    """Coarse-to-fine matches ``(i, j, pts_i, pts_j)`` of every consecutive pair of ``grays`` and of pairs further
    apart with at least ``extra_min`` matches (:func:`pairs_of`), and the names of the pairs that fell back.

    ``fallback(i, j)`` returns the matches of a consecutive pair the coarse step could not handle (full-resolution
    SIFT in :func:`ptzcal.features.match_images`); pairs further apart get none (they may not overlap). A
    consecutive pair with fewer than ``min_matches`` matches either way is refused (EstimationError naming the
    images). Returns ``(pairs, fell_back, floors_px)``, ``floors_px`` each pair's ``Correspondences.systematic_px``
    (None for the plain passes and for the fallback's matches).
    """
    fell_back = []

    def matcher(i, j):
        where = pair_name(names, i, j)
        m = match_coarse_to_fine(grays[i], grays[j])
        if m is not None:
            check_coarse_parallax(m, (grays[i].shape[1], grays[i].shape[0]), source=where)
            return m.pts1, m.pts2, m.systematic_px
        if j != i + 1:  # images further apart may not overlap: no fallback for them
            return None
        fell_back.append(where)
        return *fallback(i, j), None

    found = pairs_of(names, matcher, min_matches, extra_min)
    return [p[:4] for p in found], fell_back, [p[4] for p in found]


__all__ = ["Correspondences", "check_coarse_parallax", "coarse_homography", "corners_for_tracking", "debiased",
           "good_corners", "lk_forward", "lk_track", "match_binary", "match_coarse_to_fine", "match_images",
           "orb_features", "pair_name", "pairs_of", "refine_correspondences", "systematic_px", "thread_map"]
