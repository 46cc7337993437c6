"""OpenCV's own rotating-camera pipeline (``cv2.detail``, as OpenCV's ``stitching_detailed.py``), the baseline
that ``bench_selfcal`` (a sweep of frames) and ``bench_zoom_pair`` (one zoomed pair) compare ptzcal with.

SIFT features (``cv2.detail.computeImageFeatures2``), best-of-2 nearest matches of the images within ``window``
of each other (``BestOf2NearestRangeMatcher``, match confidence 0.3), the biggest connected component, initial
cameras from the homographies (``HomographyBasedEstimator``) and ray bundle adjustment refining each image's focal
length and rotation (``BundleAdjusterRay``, refinement mask: the focal length).

OpenCV's matcher sets the confidence of a pair to 0 when it exceeds 3 ("too close images": nearly every match an
inlier, ``inliers / (8 + 0.3 matches)``), which leaves a single, well-matched pair without any measurement for the
bundle adjuster (it then fails on empty matrices). ``keep_close_pairs`` restores that confidence, the one change
to OpenCV's pipeline, so that a pair of frames can be compared at all.
"""

from __future__ import annotations

import numpy as np


def detail_cameras(images, window: int, max_features: int = 3000,
                   keep_close_pairs: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Each image's focal length (px) and rotation from cv2.detail's pipeline (module docstring).

    ``images``: BGR or gray uint8 arrays; ``keep_close_pairs``: see the module docstring. Returns
    ``(focals (n,), rotations (n, 3, 3))``, NaN for images left out of the biggest component or when the estimator
    or the bundle adjustment fails. ``rotations[k]`` is OpenCV's ``CameraParams.R`` (world from camera: the ray of
    pixel x is ``R K^-1 x``), so that ``R_j^T R_i`` maps camera i's coordinates to camera j's (checked against the
    truth of bench_zoom_pair's renders: 0.03-0.1 deg off, the other order 3-30 deg).
    """
    import cv2

    n = len(images)
    focals, rotations = np.full(n, np.nan), np.full((n, 3, 3), np.nan)
    finder = cv2.SIFT_create(max_features)
    feats = [cv2.detail.computeImageFeatures2(finder, im) for im in images]
    for k, f in enumerate(feats):
        f.img_idx = k
    matcher = cv2.detail_BestOf2NearestRangeMatcher(window, False, 0.3)
    pairs = matcher.apply2(feats)
    matcher.collectGarbage()
    if keep_close_pairs:
        for p in pairs:
            if p.src_img_idx >= 0 and p.num_inliers > 0:
                p.confidence = p.num_inliers / (8 + 0.3 * len(p.matches))
    keep = np.asarray(cv2.detail.leaveBiggestComponent(feats, pairs, 1.0)).ravel()
    ok, cams = cv2.detail_HomographyBasedEstimator().apply(feats, pairs, None)
    if not ok:
        return focals, rotations
    for c in cams:
        c.R = c.R.astype(np.float32)
    adjuster = cv2.detail_BundleAdjusterRay()
    adjuster.setConfThresh(1.0)
    mask = np.zeros((3, 3), np.uint8)
    mask[0, 0] = 1  # the focal length of each image
    adjuster.setRefinementMask(mask)
    ok, cams = adjuster.apply(feats, pairs, cams)
    if ok:
        focals[keep] = [c.focal for c in cams]
        rotations[keep] = [np.asarray(c.R, dtype=np.float64) for c in cams]
    return focals, rotations
