"""Benchmark: estimation accuracy against the Cramer-Rao bound across noise, point count and rig geometry.

Issue 6, item 1. For each configuration, Monte Carlo trials add Gaussian pixel noise to the exact
projections of a fixed synthetic rig (``ptzcal.synth.rig.make_rig``) and estimate fx, fy, ox, oy with

- ``pinv``: the textbook pseudo-inverse DLT (a34 = 1), decomposed;
- ``dlt``: the normalized homogeneous DLT (Hartley), decomposed;
- ``refined``: ``ptzcal.estimate`` (DLT refined to the maximum-likelihood estimate by Levenberg-Marquardt);
- ``opencv``: ``cv2.calibrateCamera`` on the same non-planar points with ``CALIB_USE_INTRINSIC_GUESS`` from the
  DLT, zero skew and zero distortion fixed (the same parameter set as ``refined``).

The Cramer-Rao bound of each intrinsic is ``sigma^2 [(J^T J)^-1]_kk`` with J the Jacobian of the projection at
the true parameters (``ptzcal.geometry.dlt.projection_jacobian``: fx, fy, ox, oy, rotation, translation). The
tables give RMSE / sqrt(CRLB) (1 = efficient; the bound is for unbiased estimators and holds asymptotically,
so below ~30 points the ratio can sit under or far above 1).

Sweeps: pixel noise 0.1..2 px (100 points); 6..1000 points (0.5 px); geometry at 0.5 px / 100 points: near rig
(fills ~75% of a 1280x960 image, f = 1000 px), far rig (same camera 4x farther away: ~1/4 of the image, weak
perspective), narrow field of view (f = 3000 px, 24 degrees) and wide (f = 600 px, 94 degrees), and a34 = 0
(the world origin on the camera's principal plane, where pinv breaks).

Target (issue 2): the refined estimate's MSE <= CRLB / 0.85, i.e. RMSE / sqrt(CRLB) <= 1.085, in every
configuration with >= 30 points.

Run: ``python -m benchmarks.bench_crlb_sweep [--quick]`` or ``python -m benchmarks --only crlb_sweep``.
"""

from __future__ import annotations

import warnings

import numpy as np

from benchmarks import plots
from benchmarks.common import main
from ptzcal.errors import PtzcalError
from ptzcal.geometry import dlt
from ptzcal.synth.rig import make_rig

ESTIMATORS = ("pinv", "dlt", "refined", "opencv")
NAMES = ("fx", "fy", "ox", "oy")
TARGET_RATIO = float(np.sqrt(1 / 0.85))  # RMSE / sqrt(CRLB) of MSE <= CRLB / 0.85
MIN_POINTS_TARGET = 30


def _rig(n: int, *, focal: float = 1000.0, farther: float = 1.0, a34_zero: bool = False, seed: int = 2024):
    """(world, exact pixels, K, R, T, size) of a rig; ``farther`` moves the camera away from the box centre."""
    r = make_rig(seed, n_points=n, noise_px=0.0, focal_px=focal, a34_zero=a34_zero)
    world, K, R, T = r.world, r.K, r.R, r.T
    if farther != 1.0:
        target = np.full(3, 0.5)
        C = target + farther * (r.camera_center - target)
        T = -R @ C
    proj = (world @ R.T + T) @ K.T
    return world, proj[:, :2] / proj[:, 2:], K, R, T, r.image_size


def _intrinsics_of(P) -> np.ndarray:
    K, _, _ = dlt.krt_from_camera_matrix(P)
    return np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2]])


def _opencv(world, image, size, k0) -> np.ndarray:
    import cv2

    flags = (cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3
             | cv2.CALIB_ZERO_TANGENT_DIST)
    K0 = np.array([[k0[0], 0, k0[2]], [0, k0[1], k0[3]], [0, 0, 1.0]])
    _, K, _, _, _ = cv2.calibrateCamera([world.astype(np.float32)], [image.astype(np.float32)], size, K0,
                                        np.zeros(5), flags=flags)
    return np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2]])


def evaluate(config: dict, sigma: float, trials: int, rng) -> dict:
    """RMSE / sqrt(CRLB) per estimator and intrinsic, the CRLB, and failure counts, over ``trials`` noise draws."""
    world, clean, K, R, T, size = _rig(**config)
    truth = np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2]])
    J, _ = dlt.projection_jacobian(K, R, T, world)
    crlb = sigma ** 2 * np.diag(np.linalg.inv(J.T @ J))[:4]
    errs = {k: [] for k in ESTIMATORS}
    fails = dict.fromkeys(ESTIMATORS, 0)
    for _ in range(trials):  # Monte Carlo trials; each estimate is vectorized over the points
        image = clean + rng.normal(0.0, sigma, clean.shape)
        k_dlt = None
        for name in ESTIMATORS:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    if name == "pinv":
                        est = _intrinsics_of(dlt.estimate(world, image, method="pinv", refine=False).camera_matrix)
                    elif name == "dlt":
                        est = k_dlt = _intrinsics_of(dlt.estimate(world, image, refine=False).camera_matrix)
                    elif name == "refined":
                        i = dlt.estimate(world, image).intrinsics
                        est = np.array([i.fx, i.fy, i.ox, i.oy])
                    else:
                        est = _opencv(world, image, size, k_dlt if k_dlt is not None else truth)
            except (PtzcalError, np.linalg.LinAlgError, ValueError):
                fails[name] += 1
                continue
            if not np.all(np.isfinite(est)):
                fails[name] += 1
                continue
            errs[name].append(est - truth)
    out = {"crlb": crlb, "fails": fails}
    for name in ESTIMATORS:
        e = np.array(errs[name]) if errs[name] else np.full((1, 4), np.nan)
        out[name] = np.sqrt(np.mean(np.square(e), axis=0)) / np.sqrt(crlb)
        out[name + "_rmse"] = np.sqrt(np.mean(np.square(e), axis=0))
    return out


def _row(label, res, trials):
    fails = ", ".join(f"{k} {v}" for k, v in res["fails"].items() if v) or "none"
    return [label, float(np.sqrt(res["crlb"][0])),
            *[float(res[k][0]) for k in ESTIMATORS],
            float(np.nanmax(res["refined"])), float(np.nanmax(res["opencv"])), f"{fails} / {trials}"]


COLUMNS = ["configuration", "sqrt(CRLB) fx px", "pinv fx", "dlt fx", "refined fx", "opencv fx",
           "refined max(fx,fy,ox,oy)", "opencv max(fx,fy,ox,oy)", "failures"]


def run(quick: bool = False) -> dict:
    trials = 12 if quick else 1000
    rng = np.random.default_rng(6)
    noises = (0.1, 0.5, 2.0) if quick else (0.1, 0.2, 0.5, 1.0, 2.0)
    counts = (6, 30, 100) if quick else (6, 10, 30, 100, 300, 1000)
    geometries = {
        "near rig, f 1000 px (75% of the image)": {"n": 100},
        "far rig (4x farther, 1/4 of the image)": {"n": 100, "farther": 4.0},
        "narrow FOV (f 3000 px, 24 deg)": {"n": 100, "focal": 3000.0},
        "wide FOV (f 600 px, 94 deg)": {"n": 100, "focal": 600.0},
        "a34 = 0 (origin on the principal plane)": {"n": 100, "a34_zero": True},
    }
    if quick:
        geometries = dict(list(geometries.items())[1:2] + list(geometries.items())[4:])

    noise_res = {s: evaluate({"n": 100}, s, trials, rng) for s in noises}
    count_res = {n: evaluate({"n": n}, 0.5, trials, rng) for n in counts}
    geo_res = {label: evaluate(cfg, 0.5, trials, rng) for label, cfg in geometries.items()}

    base = noise_res[0.5]
    tables = [
        {"title": f"Each intrinsic, base configuration (near rig, 100 points, 0.5 px, {trials} trials): "
                  "RMSE / sqrt(CRLB), and sqrt(CRLB) in px",
         "columns": ["estimator", *NAMES],
         "rows": [[k, *[float(v) for v in base[k]]] for k in ESTIMATORS]
         + [["sqrt(CRLB) px", *[float(v) for v in np.sqrt(base["crlb"])]]]},
        {"title": f"RMSE / sqrt(CRLB) against pixel noise (100 points, near rig, {trials} trials)",
         "columns": COLUMNS, "rows": [_row(f"noise {s} px", r, trials) for s, r in noise_res.items()]},
        {"title": f"RMSE / sqrt(CRLB) against the number of points (0.5 px, {trials} trials)",
         "columns": COLUMNS, "rows": [_row(f"{n} points", r, trials) for n, r in count_res.items()]},
        {"title": f"RMSE / sqrt(CRLB) by rig geometry (0.5 px, 100 points, {trials} trials)",
         "columns": COLUMNS, "rows": [_row(label, r, trials) for label, r in geo_res.items()]},
    ]

    targets = []
    checked = [(f"noise {s} px", r) for s, r in noise_res.items()]
    checked += [(f"{n} points", r) for n, r in count_res.items() if n >= MIN_POINTS_TARGET]
    checked += list(geo_res.items())
    worst_label, worst = max(((lbl, float(np.nanmax(r["refined"]))) for lbl, r in checked), key=lambda x: x[1])
    targets.append({"what": f"refined: worst RMSE/sqrt(CRLB) over fx, fy, ox, oy and {len(checked)} configurations "
                            f"with >= {MIN_POINTS_TARGET} points (worst: {worst_label})",
                    "target": f"<= {TARGET_RATIO:.3f} (MSE <= CRLB/0.85)", "measured": f"{worst:.3f}",
                    "met": bool(worst <= TARGET_RATIO)})
    for lbl, r in checked:
        if float(np.nanmax(r["refined"])) > TARGET_RATIO:
            targets.append({"what": f"refined within the bound: {lbl}", "target": f"<= {TARGET_RATIO:.3f}",
                            "measured": f"{float(np.nanmax(r['refined'])):.3f}", "met": False})
    a34 = [r for lbl, r in geo_res.items() if lbl.startswith("a34")]
    if a34:
        r = a34[0]
        targets.append({"what": "a34 = 0: default (refined) estimate stays at the bound while pinv breaks down",
                        "target": f"refined <= {TARGET_RATIO:.3f}, pinv > 10",
                        "measured": f"refined {np.nanmax(r['refined']):.3f}, pinv {np.nanmax(r['pinv']):.3g}",
                        "met": bool(np.nanmax(r["refined"]) <= TARGET_RATIO and np.nanmax(r["pinv"]) > 10)})
    better = [lbl for lbl, r in checked if np.nanmax(r["refined"]) <= np.nanmax(r["opencv"]) * 1.02]
    targets.append({"what": "refined at least as accurate as OpenCV calibrateCamera (worst intrinsic, within 2%)",
                    "target": f"{len(checked)} of {len(checked)} configurations",
                    "measured": f"{len(better)} of {len(checked)}", "met": len(better) == len(checked)})
    if quick:
        for t in targets:
            t["what"] += " (quick: few trials)"

    s = np.array(noises)
    series = [{"x": s, "y": [noise_res[v][k + "_rmse"][0] for v in noises], "label": k} for k in ESTIMATORS]
    series.append({"x": s, "y": [np.sqrt(noise_res[v]["crlb"][0]) for v in noises], "label": "Cramer-Rao bound",
                   "style": "k--"})
    p1 = plots.line_plot("crlb_sweep_rmse_vs_noise", series, xlabel="pixel noise sigma (px)",
                         ylabel="RMSE of fx (px)", title=f"fx accuracy, 100 points, {trials} trials",
                         logx=True, logy=True)
    c = np.array(counts)
    series = [{"x": c, "y": [count_res[n][k][0] for n in counts], "label": k} for k in ESTIMATORS]
    p2 = plots.line_plot("crlb_sweep_ratio_vs_points", series, xlabel="number of points",
                         ylabel="RMSE / sqrt(CRLB) of fx", title=f"efficiency, 0.5 px noise, {trials} trials",
                         logx=True, logy=True, hlines=[{"y": 1.0, "label": "bound"},
                                                       {"y": TARGET_RATIO, "label": "target", "style": "--"}])
    return {"name": "crlb_sweep", "tables": tables, "targets": targets, "plots": [p for p in (p1, p2) if p],
            "notes": ["Ratios are RMSE / sqrt(CRLB) per intrinsic (1 = the bound). pinv and dlt are decomposed "
                      "without refinement; opencv is cv2.calibrateCamera from the DLT guess with the same "
                      "parameters free (fx, fy, ox, oy, pose). Monte Carlo standard error of a ratio: about "
                      f"{100 / np.sqrt(2 * trials):.1f}% ({trials} trials), so the worst of many ratios sits a few "
                      "percent above its true value."]}


if __name__ == "__main__":
    main(run)
