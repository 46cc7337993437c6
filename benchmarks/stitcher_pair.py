"""OpenCV's Stitcher on one pair, the baseline of benchmarks/bench_pan.py (in-process and as a whole process).

``python benchmarks/stitcher_pair.py A.png B.png`` prints JSON ``{"R12": 3x3, "focal": px}`` (null when the
Stitcher fails): ``cv2.Stitcher_create(cv2.Stitcher_PANORAMA)``, ``estimateTransform([a, b])``, ``cameras()``;
the focal is in work-scale pixels, rescaled by ``workScale()``; camera R is camera-to-panorama, so the relative
rotation is ``R12 = R_2^T R_1``. Only cv2 and numpy are imported, as a user's script would.
"""

from __future__ import annotations

import json
import sys

import numpy as np


def stitcher_rotation(img1, img2):
    import cv2

    st = cv2.Stitcher_create(cv2.Stitcher_PANORAMA)
    if st.estimateTransform([img1, img2]) != cv2.Stitcher_OK:
        return None
    R1, R2 = (np.asarray(c.R, dtype=np.float64) for c in st.cameras())
    return {"R12": R2.T @ R1, "focal": float(st.cameras()[0].focal) / st.workScale()}


if __name__ == "__main__":
    import cv2

    out = stitcher_rotation(cv2.imread(sys.argv[1]), cv2.imread(sys.argv[2]))
    print(json.dumps(None if out is None else {"R12": out["R12"].tolist(), "focal": out["focal"]}))
