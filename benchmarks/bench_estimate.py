"""Benchmark ``ptzcal estimate``: speed against the textbook DLT, accuracy against the Cramer-Rao bound.

1. Speed: ``estimate(refine=False)`` (normalized DLT from the 12 x 12 normal matrix built from blocked
   moment sums) against the textbook normalized DLT (build the 2n x 12 matrix A, ``np.linalg.svd``) on
   the same points, 10^2 .. 10^6 points, best of several repeats, with the RMS of both answers.
   Target: >= 6x at 10^6 points, same RMS.
2. Accuracy: Monte Carlo over pixel noise (0.5 px) on a fixed synthetic rig (100 points, 1280 x 960,
   f = 1000 px). MSE of fx, fy, ox, oy for pinv, DLT, the refined ML estimate and OpenCV
   (``cv2.calibrateCamera`` on the non-planar rig with CALIB_USE_INTRINSIC_GUESS from the DLT, zero
   distortion fixed), against the Cramer-Rao bound ``sigma^2 [(J^T J)^-1]_kk`` with J the projection
   Jacobian at the true parameters (zero skew). Target: refined MSE <= CRLB / 0.85 for each.

Run: ``python -m benchmarks.bench_estimate [--quick]``.
"""

from __future__ import annotations

import numpy as np

from benchmarks.common import best_time, main
from ptzcal.geometry import dlt
from ptzcal.synth.rig import make_rig


def textbook_dlt(world, image):
    """The baseline: the obvious normalized DLT (build A, 2n x 12, and SVD it), without input checks."""
    return dlt.dlt_svd(world, image, check=False)


def volume_points(n: int, seed: int = 0, noise_px: float = 0.5):
    """n points uniform in the rig's unit cube, seen by the camera of ``make_rig(seed)`` (noisy pixels)."""
    rig = make_rig(seed, n_points=10, noise_px=0.0)
    rng = np.random.default_rng(seed)
    world = rng.random((n, 3))
    proj = world @ rig.P[:, :3].T + rig.P[:, 3]
    image = proj[:, :2] / proj[:, 2:] + rng.normal(0.0, noise_px, (n, 2))
    return world, image


def rms(P, world, image) -> float:
    return float(np.sqrt(np.mean(dlt.reprojection_errors(P, world, image) ** 2)))


def speed(quick: bool):
    sizes = [10 ** k for k in (2, 3, 4)] if quick else [10 ** k for k in (2, 3, 4, 5, 6)]
    rows = []
    for n in sizes:
        world, image = volume_points(n)
        rep = 5 if n >= 10 ** 5 else 9
        t_fast = t_book = float("inf")
        for _ in range(rep):  # interleaved, best of each: the machine is shared, the load drifts
            t, est = best_time(dlt.estimate, world, image, refine=False, repeat=1)
            t_fast = min(t_fast, t)
            t, P_book = best_time(textbook_dlt, world, image, repeat=1)
            t_book = min(t_book, t)
        r_fast, r_book = est.rms_px, rms(P_book, world, image)
        rows.append([n, t_fast, t_book, t_book / t_fast, r_fast, r_book, abs(r_fast - r_book) / r_book])
    return rows


def intrinsics_of(P, world):
    K, _, _ = dlt.krt_from_camera_matrix(P, world.mean(axis=0))
    return np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2]])


def opencv_intrinsics(world, image, size, K0):
    import cv2

    flags = (cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3
             | cv2.CALIB_ZERO_TANGENT_DIST)
    _, K, _, _, _ = cv2.calibrateCamera([world.astype(np.float32)], [image.astype(np.float32)], size,
                                        K0.copy(), np.zeros(5), flags=flags)
    return np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2]])


def accuracy(quick: bool):
    trials = 40 if quick else 1000
    sigma = 0.5
    rig = make_rig(2024, n_points=100, noise_px=0.0)
    truth = np.array([rig.K[0, 0], rig.K[1, 1], rig.K[0, 2], rig.K[1, 2]])
    J, _ = dlt.projection_jacobian(rig.K, rig.R, rig.T, rig.world)
    crlb = sigma ** 2 * np.diag(np.linalg.inv(J.T @ J))[:4]
    rng = np.random.default_rng(7)
    errs = {k: [] for k in ("pinv", "dlt", "refined", "opencv")}
    for _ in range(trials):  # Monte Carlo trials, each vectorized
        image = rig.image_clean + rng.normal(0.0, sigma, rig.image_clean.shape)
        p_pinv = dlt.estimate(rig.world, image, method="pinv", refine=False).camera_matrix
        p_dlt = dlt.estimate(rig.world, image, refine=False).camera_matrix
        ref = dlt.estimate(rig.world, image).intrinsics
        errs["pinv"].append(intrinsics_of(p_pinv, rig.world) - truth)
        k_dlt = intrinsics_of(p_dlt, rig.world)
        errs["dlt"].append(k_dlt - truth)
        errs["refined"].append(np.array([ref.fx, ref.fy, ref.ox, ref.oy]) - truth)
        K0 = np.array([[k_dlt[0], 0, k_dlt[2]], [0, k_dlt[1], k_dlt[3]], [0, 0, 1.0]])
        errs["opencv"].append(opencv_intrinsics(rig.world, image, rig.image_size, K0) - truth)
    rows = []
    mse = {}
    for k, e in errs.items():
        mse[k] = np.mean(np.square(e), axis=0)
        rows.append([k] + list(mse[k]) + list(crlb / mse[k]))
    rows.append(["CRLB"] + list(crlb) + [1.0] * 4)
    return rows, mse, crlb, trials


def run(quick: bool = False) -> dict:
    srows = speed(quick)
    arows, mse, crlb, trials = accuracy(quick)
    big = srows[-1]
    targets = [
        {"what": f"estimate(refine=False) vs textbook DLT speed at {big[0]:.0e} points",
         "target": ">= 6x", "measured": f"{big[3]:.1f}x", "met": bool(big[3] >= 6.0)},
        {"what": f"same RMS as the textbook DLT (relative difference, {big[0]:.0e} points)",
         "target": "<= 1e-6", "measured": f"{big[6]:.1e}", "met": bool(big[6] <= 1e-6)},
    ]
    for i, name in enumerate(("fx", "fy", "ox", "oy")):
        eff = crlb[i] / mse["refined"][i]
        targets.append({"what": f"refined {name}: CRLB / MSE ({trials} trials)", "target": ">= 0.85",
                        "measured": f"{eff:.3f}", "met": bool(eff >= 0.85)})
    return {
        "name": "estimate",
        "tables": [
            {"title": "Speed: estimate(refine=False) vs textbook normalized DLT (2n x 12 A + SVD), best time",
             "columns": ["points", "ptzcal s", "textbook s", "speed-up", "RMS ptzcal px", "RMS textbook px",
                         "RMS rel. diff"],
             "rows": srows},
            {"title": f"Accuracy: MSE (px^2) of fx, fy, ox, oy over {trials} noise trials (0.5 px, 100 points) "
                      "and efficiency CRLB / MSE",
             "columns": ["estimator", "MSE fx", "MSE fy", "MSE ox", "MSE oy",
                         "eff fx", "eff fy", "eff ox", "eff oy"],
             "rows": arows},
        ],
        "targets": targets,
        "plots": [],
    }


if __name__ == "__main__":
    main(run)
