"""Benchmark: speed scaling of estimate and decompose from 10^2 to 10^6, against baselines and a memory floor.

Issue 6, item 2. All times are the best of several repeats in this run on this machine; speed is a ratio.

- ``estimate(refine=False)`` (normalized DLT, 12 x 12 normal matrix from moment sums) against the textbook
  normalized DLT (build the 2n x 12 matrix, ``np.linalg.svd``; ``benchmarks.bench_estimate.textbook_dlt``),
  10^2..10^6 points.
- ``estimate()`` (DLT then Levenberg-Marquardt to the ML estimate with standard errors) against OpenCV's
  nonlinear calibration on the same non-planar points (``cv2.calibrateCamera``, intrinsic guess, zero distortion
  fixed), 10^2..10^5 points (OpenCV takes minutes at 10^6).
- ``decompose`` on a stack of N camera matrices (one batched call) against ``cv2.decomposeProjectionMatrix`` in a
  Python loop, N = 10^2..10^6. Above 10^4 matrices the loop is timed on 10^4 of them and scaled linearly
  (it is a loop: its time per matrix does not depend on N; the table says which rows are scaled).
- Round 2: the same decompose kernel with the whole stack as one block (``unblocked``: the round-1 layout, every
  temporary N long), same matrices, same run, and the time per matrix, which should not grow with N.
- The memory-bandwidth floor: the time of ``np.sum`` over the same input array (points: N x 5 float64;
  matrices: N x 12 float64) — no method that reads its input can be faster. ``x floor`` is time / floor.

Run: ``python -m benchmarks.bench_speed_scaling [--quick]`` or ``python -m benchmarks --only speed_scaling``.
"""

from __future__ import annotations

import warnings

import numpy as np

from benchmarks import plots
from benchmarks.bench_decompose import cv2_loop, ours_unblocked
from benchmarks.bench_estimate import textbook_dlt, volume_points
from benchmarks.common import best_time, main
from ptzcal.geometry import dlt
from ptzcal.geometry.decompose import decompose
from ptzcal.synth.stack import make_stack

LOOP_CAP = 10_000


def _floor(arrays) -> float:
    """Best time of np.sum over the input arrays: reading the input once."""
    t, _ = best_time(lambda: sum(float(np.sum(a)) for a in arrays), repeat=5)
    return t


def _opencv_refine(world, image, K0):
    import cv2

    flags = (cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3
             | cv2.CALIB_ZERO_TANGENT_DIST)
    return cv2.calibrateCamera([world.astype(np.float32)], [image.astype(np.float32)], (1280, 960), K0.copy(),
                               np.zeros(5), flags=flags)


def _repeat(n: int) -> int:
    return 3 if n >= 10 ** 5 else 5


def estimate_rows(sizes, refine_max: int):
    dlt_rows, ref_rows = [], []
    for n in sizes:
        world, image = volume_points(n)
        floor = _floor([world, image])
        rep = _repeat(n)
        t_dlt, est = best_time(dlt.estimate, world, image, refine=False, repeat=rep)
        t_book, _ = best_time(textbook_dlt, world, image, repeat=rep)
        dlt_rows.append([n, t_dlt, t_book, t_book / t_dlt, floor, t_dlt / floor])
        if n > refine_max:
            continue
        t_ref, ref = best_time(dlt.estimate, world, image, repeat=max(1, rep - 2))
        K0 = ref.intrinsics.K if ref.intrinsics is not None else dlt.krt_from_camera_matrix(est.camera_matrix)[0]
        t_cv, cv = best_time(_opencv_refine, world, image, K0, repeat=max(1, rep - 2))
        ref_rows.append([n, t_ref, t_cv, t_cv / t_ref, ref.rms_px, float(cv[0]), t_ref / floor])
    return dlt_rows, ref_rows


def decompose_rows(sizes):
    rows = []
    for n in sizes:
        P = make_stack(n, seed=1)[0]
        floor = _floor([P])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t_ours, _ = best_time(decompose, P, repeat=_repeat(n))
        m = min(n, LOOP_CAP)
        t_loop, _ = best_time(cv2_loop, P[:m], repeat=3 if m < LOOP_CAP else 2)
        t_loop *= n / m
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t_flat, _ = best_time(ours_unblocked, P, "trucco", repeat=_repeat(n))
        rows.append([n, t_ours, t_loop, "timed" if m == n else f"scaled from {m}", t_loop / t_ours, floor,
                     t_ours / floor, t_ours / n * 1e6, t_flat, t_flat / t_ours])
    return rows


def run(quick: bool = False) -> dict:
    sizes = [10 ** k for k in (2, 3, 4)] if quick else [10 ** k for k in (2, 3, 4, 5, 6)]
    refine_max = sizes[-1] if quick else 10 ** 5  # OpenCV takes minutes at 10^6 points
    dlt_rows, ref_rows = estimate_rows(sizes, refine_max)
    dec_rows = decompose_rows(sizes)
    big = sizes[-1]
    d, r, m = dlt_rows[-1], ref_rows[-1], dec_rows[-1]
    m5 = next((x for x in dec_rows if x[0] == 10 ** 5), m)
    targets = [
        {"what": f"estimate(refine=False) vs textbook DLT (2n x 12 + SVD) at {big:.0e} points",
         "target": ">= 6x", "measured": f"{d[3]:.1f}x", "met": bool(d[3] >= 6)},
        {"what": f"decompose (batched) vs cv2.decomposeProjectionMatrix loop at {m5[0]:.0e} matrices (issue 2)",
         "target": ">= 20x", "measured": f"{m5[4]:.1f}x", "met": bool(m5[4] >= 20)},
        {"what": f"decompose (batched) vs the loop at {big:.0e} matrices (round-2 goal: no drop with N)",
         "target": ">= 20x", "measured": f"{m[4]:.1f}x", "met": bool(m[4] >= 20)},
        {"what": f"estimate (refined, ML) vs cv2.calibrateCamera on the same points at {r[0]:.0e} points",
         "target": ">= 1x (not slower than OpenCV)", "measured": f"{r[3]:.2f}x", "met": bool(r[3] >= 1)},
    ]
    if quick:
        for t in targets:
            t["what"] += " (quick: small N, not the target size)"
    series = [
        {"x": sizes, "y": [x[1] for x in dlt_rows], "label": "estimate dlt (ptzcal)"},
        {"x": sizes, "y": [x[2] for x in dlt_rows], "label": "textbook DLT (2n x 12 + SVD)", "style": "--o"},
        {"x": [x[0] for x in ref_rows], "y": [x[1] for x in ref_rows], "label": "estimate refined (ptzcal)"},
        {"x": [x[0] for x in ref_rows], "y": [x[2] for x in ref_rows], "label": "cv2.calibrateCamera",
         "style": "--s"},
        {"x": sizes, "y": [x[1] for x in dec_rows], "label": "decompose (ptzcal, batched)"},
        {"x": sizes, "y": [x[2] for x in dec_rows], "label": "cv2.decomposeProjectionMatrix loop", "style": "--^"},
        {"x": sizes, "y": [x[4] for x in dlt_rows], "label": "floor: np.sum over the points", "style": "k:"},
    ]
    png = plots.line_plot("speed_scaling", series, xlabel="points / matrices", ylabel="best time (s)",
                          title="Speed scaling (log-log)", logx=True, logy=True, size=(7.0, 4.8))
    return {
        "name": "speed_scaling",
        "tables": [
            {"title": "estimate(refine=False): ptzcal DLT vs the textbook DLT, and the memory floor",
             "columns": ["points", "ptzcal s", "textbook s", "speed-up", "floor s (np.sum)", "ptzcal x floor"],
             "rows": dlt_rows},
            {"title": "estimate() refined to the ML estimate vs cv2.calibrateCamera (intrinsic guess, no distortion; "
                      f"up to {refine_max:.0e} points: OpenCV needs minutes at 10^6)",
             "columns": ["points", "ptzcal s", "opencv s", "speed-up", "RMS ptzcal px", "RMS opencv px",
                         "ptzcal x floor"],
             "rows": ref_rows},
            {"title": "decompose: one batched call vs cv2.decomposeProjectionMatrix in a Python loop",
             "columns": ["matrices", "ptzcal s", "opencv loop s", "loop timing", "speed-up", "floor s (np.sum)",
                         "ptzcal x floor", "ptzcal us/matrix", "unblocked s (round-1 layout)", "blocked gain"],
             "rows": dec_rows},
        ],
        "targets": targets,
        "plots": [png] if png else [],
    }


if __name__ == "__main__":
    main(run)
