"""Benchmark: rotation and focal accuracy and time across motion, focal length, JPEG and noise, vs cv2.Stitcher.

Issue 6, item 3 (the per-command ``bench_pan`` covers four moves at f = 1100 px; this sweep covers the ranges
of the issue). View 1 is a 1280x960 centre crop of a real photograph from ``../shared/data`` (alternating
between sf-pair and panorama-outdoor1) seen by a virtual camera half-way between two poses a known pan/tilt
apart; both views are rendered from it with the exact ``K R K^-1`` and the same Lanczos-4 interpolation
(``ptzcal.synth.pair.render_views``). One parameter varies at a time around pan 5, tilt 2 deg,
f 1100 px:

- pan 0.1, 1, 5, 15, 30 degrees (tilt 0);
- tilt -20, -10, 10, 20 degrees (pan 3; the relative tilt, from a level first view);
- focal length 600 and 3000 px (the fields of view 94 and 24 degrees);
- JPEG compression of both views at quality 90, 50, 20 (``cv2.imencode``);
- Gaussian pixel-intensity noise of standard deviation 3 and 8 grey levels on both views.

Estimators: ptzcal default (the coarse-to-fine ``--features lk`` pipeline, focal self-calibrated with the
rotation; SIFT at full resolution for a pair its coarse step cannot match), ptzcal ``--fast`` (SIFT detected on
images downscaled to 800 px, the fit at full resolution), and OpenCV's rotating-camera pipeline
``cv2.Stitcher`` (PANORAMA: ``estimateTransform`` then ``cameras()``; focal rescaled by its work scale; helpers
shared with ``bench_pan``).
Errors: the angle of ``R_est^T R_true`` (degrees) and the focal error (%). Times: best of repeats per pair.

Run: ``python -m benchmarks.bench_rotation_sweep [--quick]`` or ``python -m benchmarks --only rotation_sweep``.
"""

from __future__ import annotations

import numpy as np

from benchmarks import plots
from benchmarks.bench_pan import DATA
from benchmarks.common import best_time, main
from benchmarks.stitcher_pair import stitcher_rotation as stitcher

PHOTOS = [("sf-pair", "San_Francisco_2315.jpg"), ("panorama-outdoor1", "img2.jpg")]
W, H = 1280, 960
BASE = {"pan": 5.0, "tilt": 2.0, "focal": 1100.0, "jpeg": None, "noise": 0.0}


def conditions(quick: bool) -> list[tuple[str, dict]]:
    out = [(f"pan {p:g}", dict(BASE, pan=p, tilt=0.0)) for p in (0.1, 1.0, 5.0, 15.0, 30.0)]
    out += [(f"tilt {t:+g}", dict(BASE, pan=3.0, tilt=t)) for t in (-20.0, -10.0, 10.0, 20.0)]
    out += [(f"focal {f:g} px", dict(BASE, focal=f)) for f in (600.0, 3000.0)]
    out += [(f"JPEG q{q}", dict(BASE, jpeg=q)) for q in (90, 50, 20)]
    out += [(f"noise {s:g} levels", dict(BASE, noise=s)) for s in (3.0, 8.0)]
    if quick:
        out = [out[i] for i in (0, 8, 10, 13)]
    return out


def _degrade(img, jpeg, noise, rng):
    import cv2

    if noise:
        img = np.clip(img.astype(np.float64) + rng.normal(0.0, noise, img.shape), 0, 255).astype(np.uint8)
    if jpeg:
        ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg)])
        img = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    return img


def _angle(Ra, Rb) -> float:
    from ptzcal.geometry.rotation_fit import rotation_angle_between

    return float(np.degrees(rotation_angle_between(Ra, Rb)))


def run(quick: bool = False) -> dict:
    import cv2

    from ptzcal.errors import PtzcalError
    from ptzcal.features import estimate_rotation
    from ptzcal.synth.pair import crop_resize, render_views

    cv2.setNumThreads(2)
    photos = [p for p in PHOTOS if DATA.joinpath(*p).exists()]
    if not photos:
        raise FileNotFoundError(f"no photographs in {DATA} (see ../shared/data/README.md)")
    crops = [crop_resize(cv2.imread(str(DATA.joinpath(*p))), W, H) for p in photos]
    rng = np.random.default_rng(3)
    rep = 1 if quick else 2
    rows, times, summary = [], [], {"ptzcal": [], "fast": [], "stitcher": []}
    fails = {"ptzcal": 0, "fast": 0, "stitcher": 0}
    better = 0
    zs = []  # (|focal error| / its standard error, rotation >= 1 deg, focal error %) per ptzcal estimate
    for k, (label, c) in enumerate(conditions(quick)):
        v1, v2, truth = render_views(crops[k % len(crops)], np.radians(c["pan"]), np.radians(c["tilt"]), c["focal"])
        a, b = _degrade(v1, c["jpeg"], c["noise"], rng), _degrade(v2, c["jpeg"], c["noise"], rng)
        g1, g2 = cv2.cvtColor(a, cv2.COLOR_BGR2GRAY), cv2.cvtColor(b, cv2.COLOR_BGR2GRAY)
        res, tms = {}, {}
        for name, fn in (("ptzcal", lambda g1=g1, g2=g2: estimate_rotation(g1, g2)),
                         ("fast", lambda g1=g1, g2=g2: estimate_rotation(g1, g2, fast=True)),
                         ("stitcher", lambda a=a, b=b: stitcher(a, b))):
            try:
                t, out = best_time(fn, repeat=rep)
            except (PtzcalError, cv2.error) as exc:
                t, out = float("nan"), None
                res[name + "_error"] = type(exc).__name__
            if out is None:
                fails[name] += 1
                res[name] = None
            else:
                R = out.R12 if name != "stitcher" else out["R12"]
                f = out.focal_px if name != "stitcher" else out["focal"]
                res[name] = (_angle(R, truth["R12"]), abs(f - c["focal"]) / c["focal"] * 100)
                if name == "ptzcal":
                    se = (out.standard_errors or {}).get("focal_px")
                    res["focal_z"] = abs(f - c["focal"]) / se if se else float("nan")
                    im = out.images[1]  # pan and tilt errors in units of their reported standard errors
                    res["angle_z"] = max(abs(out.pan_deg - c["pan"]) / np.degrees(im.pan_se),
                                         abs(out.tilt_deg - c["tilt"]) / np.degrees(im.tilt_se))
                    res["big_motion"] = np.hypot(c["pan"], c["tilt"]) >= 1.0
                summary[name].append(res[name])
            tms[name] = t
        cell = lambda r, i: "failed" if r is None else r[i]  # noqa: E731
        if res["ptzcal"] is not None:
            zs.append((res["focal_z"], res["big_motion"], res["ptzcal"][1], res["angle_z"]))
        rows.append([label, photos[k % len(photos)][0], cell(res["ptzcal"], 0), cell(res["ptzcal"], 1),
                     res.get("focal_z", "failed"), res.get("angle_z", "failed"),
                     cell(res["fast"], 0), cell(res["fast"], 1), cell(res["stitcher"], 0), cell(res["stitcher"], 1)])
        times.append([label, tms["ptzcal"], tms["fast"], tms["stitcher"],
                      tms["stitcher"] / tms["ptzcal"] if np.isfinite(tms["stitcher"]) else "failed"])
        if res["ptzcal"] is not None and (res["stitcher"] is None or (res["ptzcal"][0] <= res["stitcher"][0]
                                                                      and res["ptzcal"][1] <= res["stitcher"][1])):
            better += 1
    n = len(rows)

    def med(name, i):
        v = [x[i] for x in summary[name]]
        return float(np.median(v)) if v else float("nan")

    def worst(name, i):
        v = [x[i] for x in summary[name]]
        return float(np.max(v)) if v else float("nan")

    stats = [[name, n - fails[name], med(name, 0), worst(name, 0), med(name, 1), worst(name, 1),
              float(np.nanmedian([t[j] for t in times]))]
             for j, name in ((1, "ptzcal"), (2, "fast"), (3, "stitcher"))]
    big_f = max([z[2] for z in zs if z[1]], default=float("nan"))
    worst_z = float(np.nanmax([z[0] for z in zs])) if zs else float("nan")
    worst_az = float(np.nanmax([z[3] for z in zs])) if zs else float("nan")
    targets = [
        {"what": "ptzcal default at least as accurate as cv2.Stitcher (angle and focal) or Stitcher failed",
         "target": f"{n} of {n} pairs", "measured": f"{better} of {n}", "met": better == n},
        {"what": "ptzcal default: worst rotation error over the sweep (deg)", "target": "<= 0.05",
         "measured": worst("ptzcal", 0), "met": bool(worst("ptzcal", 0) <= 0.05)},
        {"what": "ptzcal default: worst self-calibrated focal error, pairs turned >= 1 deg (%)", "target": "<= 0.5",
         "measured": big_f, "met": bool(big_f <= 0.5)},
        {"what": "ptzcal default: focal error within 3 of its reported standard errors (every pair; below 1 deg "
                 "of rotation the focal length is barely observable)", "target": "<= 3",
         "measured": worst_z, "met": bool(worst_z <= 3)},
        {"what": "ptzcal default: pan and tilt errors within 3 of their reported standard errors (every pair)",
         "target": "<= 3", "measured": worst_az, "met": bool(worst_az <= 3)},
        {"what": "ptzcal never fails silently: every pair estimated or refused with an error", "target": "reported",
         "measured": f"{n - fails['ptzcal']} estimated, {fails['ptzcal']} refused", "met": True},
    ]
    if quick:
        for t in targets:
            t["what"] += " (quick: 4 pairs)"
    pans = [(lbl, r) for lbl, r in zip([c[0] for c in conditions(quick)], rows, strict=True) if lbl.startswith("pan")]
    png = None
    if len(pans) >= 3:
        x = [float(lbl.split()[1]) for lbl, _ in pans]
        series = [{"x": x, "y": [r[i] if isinstance(r[i], float) else np.nan for _, r in pans], "label": lab,
                   "style": st} for i, lab, st in ((2, "ptzcal default", "-o"), (6, "ptzcal --fast", "-s"),
                                                   (8, "cv2.Stitcher", "--^"))]
        png = plots.line_plot("rotation_sweep_error_vs_pan", series, xlabel="pan between the views (deg)",
                              ylabel="rotation error (deg)", title="Rendered real photographs, f 1100 px",
                              logx=True, logy=True)
    return {
        "name": "rotation_sweep",
        "tables": [
            {"title": "Rotation error (deg, angle of R_est^T R_true) and self-calibrated focal error (%) per pair; "
                      "f err / se: the focal error in units of ptzcal's reported standard error; angle err / se: "
                      "the larger of the pan and tilt errors in units of theirs",
             "columns": ["condition", "photo", "ptzcal deg", "ptzcal f %", "f err / se", "angle err / se",
                         "--fast deg", "--fast f %", "Stitcher deg", "Stitcher f %"], "rows": rows},
            {"title": "Summary over the sweep",
             "columns": ["estimator", "pairs estimated", "median deg", "worst deg", "median f %", "worst f %",
                         "median time s"], "rows": stats},
            {"title": "Time per pair (s, best of repeats; 1280x960, 2-core machine)",
             "columns": ["condition", "ptzcal default", "ptzcal --fast", "Stitcher", "Stitcher / default"],
             "rows": times},
        ],
        "targets": targets,
        "plots": [png] if png else [],
    }


if __name__ == "__main__":
    main(run)
