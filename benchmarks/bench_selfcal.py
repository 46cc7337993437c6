"""Benchmark of ``ptzcal selfcal`` against the truth of synthetic sweeps (zoom 1x to 10x).

Sweep: a 1280x720 camera, f = 900 px at zoom 0 to 9000 px at zoom 1 over five zoom steps (geometric), principal
point drifting 3 px / -2 px, k1 from -0.12 (wide) to -0.01 (tele), tilt-axis error 0.3 deg, base roll -0.2 deg,
0.01 deg per device unit on both axes (tilt counting down); at each zoom a 4 x 3 grid of pans and tilts 0.3 field
of view apart (60 frames), matched pixels of every overlapping pair (``synth.sweep.overlapping_pairs``) with
0.3 px Gaussian noise. Then the same sweep with a moving object in a fifth of the frames (a quarter of those
frames' matches displaced together by 15-40 px). Errors against the truth, in units of the reported standard
errors too; the cross-validation's ``model_px`` per zoom step.

Run: ``python -m benchmarks.bench_selfcal [--quick]`` (quick: 40 instead of 120 matches per pair).
"""

from __future__ import annotations

import time

import numpy as np

from benchmarks.common import main


def _sweep(points: int, seed: int = 1):
    from ptzcal.synth.sweep import HeadErrors, commanded_grid, default_model, make_sweep, overlapping_pairs

    m = default_model((1280, 720), (900.0, 9000.0), k1_range=(-0.12, -0.01))
    head = HeadErrors(0.3, -0.2)
    cmd = commanded_grid(m, [0.0, 0.25, 0.5, 0.75, 1.0], cols=4, rows=3, tilt_center_deg=-10.0, spacing=0.3)
    cmd[:, :2] = np.round(cmd[:, :2])
    s = make_sweep(seed, n_points=points, noise_px=0.3, model=m, commanded=cmd, head=head,
                   pairs=overlapping_pairs(m, cmd, head))
    return m, s, [(p.first, p.second, p.pts1, p.pts2) for p in s.pairs if len(p.pts1) >= 20]


def _occlude(pairs, n_frames, seed=3):
    rng = np.random.default_rng(seed)
    bad = set(rng.choice(n_frames, n_frames // 5, replace=False).tolist())
    out = []
    for i, j, p1, p2 in pairs:
        if i in bad or j in bad:
            p2 = p2.copy()
            p2[: len(p2) // 4] += rng.uniform(15, 40, 2)
        out.append((i, j, p1, p2))
    return out


def run(quick: bool = False) -> dict:
    from ptzcal.selfcal import calibrate_matches

    m, s, pairs = _sweep(40 if quick else 120)
    t0 = time.perf_counter()
    res = calibrate_matches(pairs, s.device_pan, s.device_tilt, s.zoom, (1280, 720), holdout=0.2)
    wall = time.perf_counter() - t0
    fit = res.fit
    tf = np.array([st.fx for st in m.zoom_table])
    pp, k1, ppse, k1se = fit.step_values()
    tpp = np.array([[st.ox, st.oy] for st in m.zoom_table])
    tk1 = np.array([st.distortion[0] for st in m.zoom_table])
    cv = {r["zoom"]: r for r in res.cross_validation["per_zoom"]}
    rows, worst = [], {"f": 0.0, "pp": 0.0, "k1": 0.0, "se": 0.0, "cv": 0.0}
    for k, z in enumerate(fit.obs.steps):
        fe = 100 * (fit.focal_px[k] / tf[k] - 1)
        ppe = np.abs(pp[k] - tpp[k])
        k1e = abs(k1[k] - tk1[k])
        nse = max(abs(fit.focal_px[k] - tf[k]) / fit.focal_se_px[k], *(ppe / ppse[k]), k1e / k1se[k])
        wide = np.degrees(2 * np.arctan(640 / tf[k])) > 30  # k1 is a target where the field of view shows it
        worst["f"] = max(worst["f"], abs(fe))
        worst["pp"] = max(worst["pp"], float(ppe.max()))
        worst["k1"] = max(worst["k1"], k1e if wide else 0.0)
        worst["se"] = max(worst["se"], nse)
        worst["cv"] = max(worst["cv"], cv.get(z, {}).get("model_px", 0.0))
        rows.append([f"{z:g}", f"{tf[k]:.0f}", f"{fe:+.4f}", f"{100 * fit.focal_se_px[k] / tf[k]:.4f}",
                     f"{ppe[0]:.3f} / {ppe[1]:.3f}", f"{k1e:.5f}", f"{nse:.1f}",
                     f"{cv.get(z, {}).get('model_px', float('nan')):.3f}", f"{cv.get(z, {}).get('rms_px', 0):.3f}"])
    axes = []
    for name, got, truth in (("pan_scale", np.degrees(fit.pan_scale), 0.01),
                             ("tilt_scale", np.degrees(fit.tilt_scale), 0.01),
                             ("tilt_offset", np.degrees(fit.tilt_offset), 0.0),
                             ("tilt_axis_error", np.degrees(fit.tilt_axis_error), 0.3),
                             ("base_roll", np.degrees(fit.base_roll), -0.2)):
        se = np.degrees(fit.se(name))
        axes.append([name, f"{truth:g}", f"{got:.6g}", f"{got - truth:+.2e}", f"{se:.2e}",
                     f"{abs(got - truth) / se:.1f}"])
        worst["se"] = max(worst["se"], abs(got - truth) / se)
    scale_rel = max(abs(np.degrees(fit.pan_scale) / 0.01 - 1), abs(np.degrees(fit.tilt_scale) / 0.01 - 1)) * 100
    axis_err = max(abs(np.degrees(fit.tilt_axis_error) - 0.3), abs(np.degrees(fit.base_roll) + 0.2),
                   abs(np.degrees(fit.tilt_offset)))
    rob = calibrate_matches(_occlude(pairs, s.n_frames), s.device_pan, s.device_tilt, s.zoom, (1280, 720),
                            holdout=0).fit
    moved = float(np.max(np.abs(rob.focal_px - fit.focal_px) / fit.focal_se_px))
    for name in ("tilt_axis_error", "base_roll", "pan_scale", "tilt_scale", "tilt_offset"):
        moved = max(moved, abs(getattr(rob, name) - getattr(fit, name)) / fit.se(name))
    targets = [
        ("focal length at every zoom step", "within 0.3 %", f"worst {worst['f']:.4f} %", worst["f"] <= 0.3),
        ("principal point", "within 2 px", f"worst {worst['pp']:.3f} px", worst["pp"] <= 2),
        ("k1 where the field of view is wide (> 30 deg)", "within 0.01", f"worst {worst['k1']:.5f}",
         worst["k1"] <= 0.01),
        ("unit scale", "within 0.05 %", f"worst {scale_rel:.4f} %", scale_rel <= 0.05),
        ("tilt offset and axis errors", "within 0.02 deg", f"worst {axis_err:.4f} deg", axis_err <= 0.02),
        ("every error against its standard error", "within 3 SE", f"worst {worst['se']:.1f} SE", worst["se"] <= 3),
        ("held-out aiming error (model_px) at every zoom", "< 0.5 px", f"worst {worst['cv']:.3f} px",
         worst["cv"] < 0.5),
        ("moving objects in 20 % of the frames", "result moves < 1 SE", f"worst {moved:.2f} SE", moved < 1.0),
    ]
    return {"name": "selfcal",
            "tables": [{"title": f"selfcal on a synthetic 60-frame sweep, zoom 1x-10x ({fit.matches} matches, "
                                 f"{res.pairs_used} pairs, {wall:.0f} s with the cross-validation)",
                        "columns": ["zoom", "true f (px)", "focal error (%)", "focal SE (%)", "pp error x / y (px)",
                                    "k1 error", "worst error / SE", "held-out model_px", "held-out RMS (px)"],
                        "rows": rows},
                       {"title": "selfcal: units (deg per unit) and head errors (deg)",
                        "columns": ["parameter", "truth", "estimate", "error", "SE", "error / SE"], "rows": axes}],
            "targets": [{"what": f"selfcal: {w}", "target": t, "measured": me, "met": bool(ok)}
                        for w, t, me, ok in targets],
            "plots": []}


if __name__ == "__main__":
    main(run)
