"""Benchmark of ``ptzcal pan`` on rendered pairs of real photographs, against OpenCV's Stitcher.

Pairs: 1280x960 centre crops of real photographs, seen by a virtual camera with f = 1100 px half-way
between two poses a known pan and tilt apart; both views rendered from the crop with the exact
``K R K^-1`` and the same Lanczos-4 interpolation (``ptzcal.synth.pair.render_views``; rendering only
view 2 and comparing it with the original pixels biases every estimator: docs/pan.md). Accuracy against
that truth: pan/tilt errors (degrees), the angle of ``R_est^T R_true``, and the focal error (%).
OpenCV: ``cv2.Stitcher_create(cv2.Stitcher_PANORAMA)``, ``estimateTransform([img1, img2])``,
``cameras()``; its focal is in work-scale pixels, rescaled by ``workScale()``; its camera R is
camera-to-panorama, so the relative rotation is ``R12 = R_2^T R_1``. Times are best of repeats,
in the same run, on the same machine (best of 3).

Run: ``python -m benchmarks.bench_pan [--quick]``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from benchmarks.common import best_time, main

DATA = Path(__file__).resolve().parent.parent.parent / "shared" / "data"
PHOTOS = [("sf-pair", "San_Francisco_2315.jpg"), ("alcatraz-pair", "alcatraz1.jpg"),
          ("panorama-outdoor1", "img2.jpg"), ("merton1", "images", "001.jpg")]
MOVES = [(5.0, 0.0, 0.0), (-10.0, 3.0, 10.0), (2.0, -6.0, 0.0), (15.0, 5.0, -10.0)]  # pan, tilt, first tilt (deg)
F = 1100.0
W, H = 1280, 960


def _pairs(quick: bool):
    import cv2

    from ptzcal.synth.pair import crop_resize, render_views

    out = []
    photos = [p for p in PHOTOS if DATA.joinpath(*p).exists()]
    for k, parts in enumerate(photos[:2] if quick else photos):
        color = crop_resize(cv2.imread(str(DATA.joinpath(*parts))), W, H)
        for pan, tilt, t1 in (MOVES[k % 2::2] if quick else MOVES):
            v1, v2, truth = render_views(color, np.radians(pan), np.radians(tilt), F, np.radians(t1))
            out.append(dict(name=f"{parts[0]} pan {pan:+g} tilt {tilt:+g} from {t1:+g}", img1=v1, img2=v2,
                            gray1=cv2.cvtColor(v1, cv2.COLOR_BGR2GRAY), gray2=cv2.cvtColor(v2, cv2.COLOR_BGR2GRAY),
                            pan=pan, tilt=tilt, tilt1=np.radians(t1), R=truth["R12"]))
    return out


def stitcher(img1, img2):
    import cv2

    st = cv2.Stitcher_create(cv2.Stitcher_PANORAMA)
    status = st.estimateTransform([img1, img2])
    if status != cv2.Stitcher_OK:
        return None
    cams = st.cameras()
    R1, R2 = (np.asarray(c.R, dtype=np.float64) for c in cams)
    return {"R12": R2.T @ R1, "focal": float(cams[0].focal) / st.workScale()}


def _errors(p, R12, focal=None):
    from ptzcal.geometry.rotation_fit import head_angles_from_rotation, rotation_angle_between

    pan, tilt, _ = np.degrees(head_angles_from_rotation(R12, p["tilt1"]))
    return {"pan": abs(pan - p["pan"]), "tilt": abs(tilt - p["tilt"]),
            "angle": np.degrees(rotation_angle_between(R12, p["R"])),
            "focal_pct": None if focal is None else abs(focal - F) / F * 100}


def run(quick: bool = False) -> dict:
    import cv2

    from ptzcal.features import detect, detect_all, estimate_rotation, match
    from ptzcal.geometry.rotation_fit import fit_rotation

    cv2.setNumThreads(2)
    pairs = _pairs(quick)
    rep = 1 if quick else 3  # best of 3 (benchmarks/common.py): the machine is shared with other jobs
    acc, spd = [], []
    worst = {"known": 0.0, "focal": 0.0, "time": 0.0, "better": True}
    for p in pairs:
        tk, fk = best_time(estimate_rotation, p["gray1"], p["gray2"], focal_px=F, tilt1=p["tilt1"], repeat=rep)
        ts, fs = best_time(estimate_rotation, p["gray1"], p["gray2"], tilt1=p["tilt1"], repeat=rep)
        tf, ff = best_time(estimate_rotation, p["gray1"], p["gray2"], tilt1=p["tilt1"], fast=True, repeat=rep)
        tcv, cv = best_time(stitcher, p["img1"], p["img2"], repeat=rep)
        ek, es, ef = _errors(p, fk.R12), _errors(p, fs.R12, fs.focal_px), _errors(p, ff.R12, ff.focal_px)
        ec = _errors(p, cv["R12"], cv["focal"]) if cv else None
        acc.append([p["name"], ek["pan"], ek["tilt"], es["pan"], es["tilt"], es["focal_pct"], ef["angle"],
                    ef["focal_pct"], ec["angle"] if ec else "failed", ec["focal_pct"] if ec else "failed"])
        spd.append([p["name"], tk, ts, tf, tcv, tcv / ts, fs.inliers])
        worst["known"] = max(worst["known"], ek["pan"], ek["tilt"])
        worst["focal"] = max(worst["focal"], es["focal_pct"])
        worst["time"] = max(worst["time"], ts)
        worst["better"] &= ec is None or (es["angle"] < ec["angle"] and es["focal_pct"] < ec["focal_pct"])
    # what dominates the default path (one pair)
    p = pairs[0]
    t_det, f1 = best_time(detect, p["gray1"], repeat=rep)
    t_both, (f1, f2) = best_time(detect_all, [p["gray1"], p["gray2"]], ["1", "2"], "sift", None, False, repeat=rep)
    t_match, (x1, x2) = best_time(match, f1, f2, repeat=rep)
    t0 = time.perf_counter()
    fit_rotation(x1, x2, None, image_size=(W, H), tilt1=p["tilt1"])
    t_fit = time.perf_counter() - t0
    speed_ratio = float(np.median([r[5] for r in spd]))
    return {
        "name": "pan",
        "tables": [
            {"title": "Accuracy on rendered 1280x960 pairs (f 1100 px): absolute errors, degrees and % of f",
             "columns": ["pair", "K known pan", "K known tilt", "self-cal pan", "self-cal tilt", "self-cal f %",
                         "--fast angle", "--fast f %", "Stitcher angle", "Stitcher f %"],
             "rows": acc},
            {"title": "Time per pair (s, best of repeats; 2-core machine)",
             "columns": ["pair", "K known", "self-cal (default)", "--fast", "Stitcher", "Stitcher / default",
                         "inliers"], "rows": spd},
            {"title": "Where the default path spends its time (one pair, s)",
             "columns": ["detect SIFT (one image)", "detect both (2 threads)", "match (8000 x 8000)",
                         "MAGSAC + fit + errors"],
             "rows": [[t_det, t_both, t_match, t_fit]]},
        ],
        "targets": [
            {"what": "K known: max pan/tilt error (deg)", "target": "<= 0.01", "measured": worst["known"],
             "met": worst["known"] <= 0.01},
            {"what": "self-calibrated focal: max error (%)", "target": "<= 0.2", "measured": worst["focal"],
             "met": worst["focal"] <= 0.2},
            {"what": "more accurate than the Stitcher on every pair (angle and focal)", "target": "all pairs",
             "measured": worst["better"], "met": bool(worst["better"])},
            {"what": "default self-calibrated path, max time per pair (s)", "target": "<= 1.5",
             "measured": worst["time"], "met": worst["time"] <= 1.5},
            {"what": "Stitcher time / ptzcal default time (median)", "target": "reported", "measured": speed_ratio,
             "met": True},
        ],
    }


if __name__ == "__main__":
    main(run)
