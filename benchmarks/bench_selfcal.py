"""Benchmark of ``ptzcal selfcal`` against the truth of synthetic sweeps (zoom 1x to 10x).

Sweep: a 1280x720 camera, f = 900 px at zoom 0 to 9000 px at zoom 1 over five zoom steps (geometric), principal
point drifting 3 px / -2 px, k1 from -0.12 (wide) to -0.01 (tele), tilt-axis error 0.3 deg, base roll -0.2 deg,
0.01 deg per device unit on both axes (tilt counting down); at each zoom a 4 x 3 grid of pans and tilts 0.3 field
of view apart (60 frames), matched pixels of every overlapping pair (``synth.sweep.overlapping_pairs``) with
0.3 px Gaussian noise. Then the same sweep with a moving object in a fifth of the frames (a quarter of those
frames' matches displaced together by 15-40 px). Errors against the truth, in units of the reported standard
errors too; the cross-validation's ``model_px`` per zoom step.

Then rendered sweeps of real photographs, end to end as a user runs them: ``ptzcal synth sweep`` renders the
frames (480x360, f = 600 px at zoom 0 to 6000 px at zoom 1 (1x-10x) over five zoom steps, a 4 x 3 grid at each,
k1 -0.10 to -0.01, the same head errors, JPEG quality 92) from a photograph taken at the base pose (photo focal
1000 px: the wide frames see it downsampled, the tele frames 6x magnified and soft), ``ptzcal selfcal`` calibrates
them (SIFT, the default window, 20 % of the frames held out) and the model file and report are compared with the
truth. OpenCV's stitching pipeline on the same frames for comparison: ``cv2.detail`` SIFT features,
``BestOf2NearestRangeMatcher`` (the same window), ``HomographyBasedEstimator`` and ``BundleAdjusterRay`` refining
a focal length per image; its focal errors per zoom step beside ptzcal's. Then the first photograph's sweep rendered
again with moving occluders in a fifth of its frames (``synth sweep --occluders 0.2``): how far each focal length,
unit scale, the tilt offset and the head's errors move, in units of the clean result's standard errors.

Run: ``python -m benchmarks.bench_selfcal [--quick]`` (quick: 40 instead of 120 matches per pair, and one photograph
at three zoom steps (1x, 3.2x, 10x) with a 3 x 3 grid instead of two photographs at five).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from benchmarks.common import main

DATA = Path(__file__).resolve().parent.parent.parent / "shared" / "data"
PHOTOS = [("sf-pair", "San_Francisco_2315.jpg"), ("alcatraz-pair", "alcatraz1.jpg")]
HEAD_DEG = (0.3, -0.2)  # tilt-axis error, base roll
OCCLUDED = 0.2  # fraction of the rendered frames with moving occluders (issue 14: "people or cars in 20 %")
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


def _synthetic(quick: bool) -> tuple[list, list]:
    """Tables and targets of the synthetic-match sweep."""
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
    return ([{"title": f"selfcal on a synthetic 60-frame sweep, zoom 1x-10x ({fit.matches} matches, "
                                 f"{res.pairs_used} pairs, {wall:.0f} s with the cross-validation)",
                        "columns": ["zoom", "true f (px)", "focal error (%)", "focal SE (%)", "pp error x / y (px)",
                                    "k1 error", "worst error / SE", "held-out model_px", "held-out RMS (px)"],
                        "rows": rows},
                       {"title": "selfcal: units (deg per unit) and head errors (deg)",
                        "columns": ["parameter", "truth", "estimate", "error", "SE", "error / SE"], "rows": axes}],
            [{"what": f"selfcal: {w}", "target": t, "measured": me, "met": bool(ok)} for w, t, me, ok in targets])


def run(quick: bool = False) -> dict:
    tables, targets = _synthetic(quick)
    photos = [p for p in PHOTOS if DATA.joinpath(*p).exists()][: 1 if quick else None]
    rendered = [_rendered_case(DATA.joinpath(*p), quick) for p in photos]
    if rendered:
        t2, g2 = _rendered_report(rendered, quick)
        occluded = _rendered_case(DATA.joinpath(*photos[0]), quick, occluders=OCCLUDED, opencv=False)
        t3, g3 = _occluder_report(rendered[0], occluded)
        tables, targets = tables + t2 + t3, targets + g2 + g3
    return {"name": "selfcal", "tables": tables, "targets": targets, "plots": []}


# ------------------------------------------------------------------------------------ rendered sweeps
def _rendered_case(photo: Path, quick: bool, occluders: float = 0.0, opencv: bool = True) -> dict:
    """Render a sweep from ``photo`` with ``ptzcal synth sweep`` (with ``occluders``: moving textured boxes pasted
    into that fraction of the frames, ``--occluders``), calibrate it with ``ptzcal selfcal`` and (with ``opencv``)
    with cv2.detail; the truth, ptzcal's model and report, OpenCV's focal lengths per frame and the times."""
    import tempfile

    import yaml
    from click.testing import CliRunner

    from ptzcal.cli.main import cli
    from ptzcal.io.camera_files import load_model

    zooms, grid = ("0,0.5,1", "3x3") if quick else ("0,0.25,0.5,0.75,1", "4x3")
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        (d / "frames").mkdir()
        runner = CliRunner()
        res = runner.invoke(cli, ["synth", "sweep", "--seed", "1", "--image-size", "480x360", "--focal-range",
                                  "600,6000", "--zoom", zooms, "--grid", grid, "--tilt-range", "-1,1",
                                  "--k1", "-0.10,-0.01", "--tilt-axis-error", str(HEAD_DEG[0]),
                                  "--base-roll", str(HEAD_DEG[1]), "--jpeg-quality", "92", "--photo", str(photo),
                                  "--photo-focal", "1000", "--render", str(d / "frames"), "--readings",
                                  str(d / "readings.txt"), "-o", str(d / "truth.yaml"),
                                  *(["--occluders", str(occluders)] if occluders else [])])
        if res.exit_code != 0:
            raise RuntimeError(f"synth sweep failed: {res.output}")
        truth = yaml.safe_load((d / "truth.yaml").read_text())
        frames = [f["image"] for f in truth["frames"]]
        t0 = time.perf_counter()
        res = runner.invoke(cli, ["selfcal", *frames, "--readings", str(d / "readings.txt"), "-o",
                                  str(d / "model.yaml"), "--report", str(d / "report.yaml")])
        wall = time.perf_counter() - t0
        if res.exit_code != 0:
            raise RuntimeError(f"selfcal failed: {res.output}")
        model, report = load_model(d / "model.yaml"), yaml.safe_load((d / "report.yaml").read_text())
        t0 = time.perf_counter()
        focals = _opencv_focals(frames) if opencv else None
        cv_wall = time.perf_counter() - t0
    return {"photo": photo.parent.name, "truth": truth, "model": model, "report": report, "wall_s": wall,
            "opencv": focals, "opencv_s": cv_wall}


def _opencv_focals(frames) -> np.ndarray:
    """OpenCV's rotating-camera pipeline (:func:`benchmarks.cv_detail.detail_cameras`: SIFT, best-of-2 matches of
    the frames within the default window, homography-based initial cameras, ray bundle adjustment refining each
    image's focal length) on the frame files. The focal length per frame (NaN for frames left out of the biggest
    component)."""
    import cv2

    from benchmarks.cv_detail import detail_cameras
    from ptzcal.selfcal import WINDOW

    return detail_cameras([cv2.imread(f) for f in frames], WINDOW)[0]


def _rendered_rows(case: dict) -> tuple[list, list, dict]:
    """Per zoom step and per axis parameter: table rows and the worst errors of one rendered case."""
    truth, model, report = case["truth"], case["model"], case["report"]
    z_frames = np.array([f["zoom"] for f in truth["frames"]])
    f_frames = np.array([f["intrinsics"]["fx"] for f in truth["frames"]])
    true_steps = {s["zoom"]: s for s in truth["model"]["ptz"]["zoom"]}
    cv = {r["zoom"]: r for r in report["cross_validation"]["per_zoom"]}
    worst = {"f": 0.0, "pp": 0.0, "k1": 0.0, "se": 0.0, "cv": 0.0, "cv_f": 0.0}
    rows = []
    for st in model.zoom_table:
        t = true_steps[st.zoom]
        se = st.extra["standard_errors"]
        fe, ppe = 100 * (st.fx / t["fx"] - 1), np.array([st.ox - t["ox"], st.oy - t["oy"]])
        k1e = st.distortion[0] - t["distortion"]["coefficients"][0]
        nse = max(abs(st.fx - t["fx"]) / se["fx"], abs(ppe[0]) / se["ox"], abs(ppe[1]) / se["oy"], abs(k1e) / se["k1"])
        wide = np.degrees(2 * np.arctan(truth["image_width"] / 2 / t["fx"])) > 30
        sel = z_frames == st.zoom
        cv_err = 100 * (case["opencv"][sel] / f_frames[sel] - 1)
        model_px = cv.get(st.zoom, {}).get("model_px", float("nan"))
        worst.update(f=max(worst["f"], abs(fe)), pp=max(worst["pp"], float(np.abs(ppe).max())),
                     k1=max(worst["k1"], abs(k1e) if wide else 0.0), se=max(worst["se"], nse),
                     cv=max(worst["cv"], model_px if np.isfinite(model_px) else 0.0),
                     cv_f=max(worst["cv_f"], float(np.nanmax(np.abs(cv_err))) if np.any(np.isfinite(cv_err))
                              else np.inf))
        rows.append([case["photo"], f"{st.zoom:g}", f"{t['fx']:.0f}", f"{fe:+.4f}", f"{100 * se['fx'] / t['fx']:.4f}",
                     f"{ppe[0]:+.3f} / {ppe[1]:+.3f}", f"{k1e:+.4f} ({se['k1']:.4f})", f"{nse:.1f}",
                     f"{model_px:.3f}", f"{np.nanmedian(cv_err):+.2f} / {cv_err[np.nanargmax(np.abs(cv_err))]:+.2f}"])
    he = report["head_errors"]
    axes = []
    for name, got, se, true in (
            ("pan scale (deg/unit)", model.pan_units.scale_deg_per_unit,
             model.pan_units.standard_errors["scale_deg_per_unit"], truth["model"]["ptz"]["pan"]["scale_deg_per_unit"]),
            ("tilt scale (deg/unit)", model.tilt_units.scale_deg_per_unit,
             model.tilt_units.standard_errors["scale_deg_per_unit"],
             truth["model"]["ptz"]["tilt"]["scale_deg_per_unit"]),
            ("tilt offset (deg)", model.tilt_units.offset_deg, model.tilt_units.standard_errors["offset_deg"],
             truth["model"]["ptz"]["tilt"]["offset_deg"]),
            ("tilt-axis error (deg)", he["tilt_axis_error_deg"], he["tilt_axis_error_deg_se"], HEAD_DEG[0]),
            ("base roll (deg)", he["base_roll_deg"], he["base_roll_deg_se"], HEAD_DEG[1])):
        axes.append([case["photo"], name, f"{true:g}", f"{got:.6g}", f"{got - true:+.2e}", f"{se:.2e}",
                     f"{abs(got - true) / se:.1f}"])
        worst["se"] = max(worst["se"], abs(got - true) / se)
        if "scale" in name:
            worst["scale"] = max(worst.get("scale", 0.0), 100 * abs(got / true - 1))
        else:
            worst["axis"] = max(worst.get("axis", 0.0), abs(got - true))
    return rows, axes, worst


def _rendered_report(cases: list, quick: bool) -> tuple[list, list]:
    """Tables and targets of the rendered sweeps."""
    rows, axes, worst = [], [], {}
    for case in cases:
        r, a, w = _rendered_rows(case)
        rows, axes = rows + r, axes + a
        worst = {k: max(v, worst.get(k, 0.0)) for k, v in w.items()}
    n = len(cases[0]["truth"]["frames"])
    times = ", ".join(f"{c['photo']} selfcal {c['wall_s']:.0f} s, cv2.detail {c['opencv_s']:.0f} s" for c in cases)
    tables = [{"title": f"selfcal on {n}-frame sweeps rendered from real photographs by `ptzcal synth sweep` "
                        f"(480x360, 1x-10x, JPEG 92; {times})",
               "columns": ["photo", "zoom", "true f (px)", "focal error (%)", "focal SE (%)", "pp error x / y (px)",
                           "k1 error (SE)", "worst error / SE", "held-out model_px",
                           "cv2.detail focal error median / worst (%)"], "rows": rows},
              {"title": "selfcal on rendered sweeps: units and head errors",
               "columns": ["photo", "parameter", "truth", "estimate", "error", "SE", "error / SE"], "rows": axes}]
    ours = worst["f"]
    checks = [
        ("focal length at every zoom step", "within 0.3 %", f"worst {ours:.4f} %", ours <= 0.3),
        ("principal point", "within 2 px", f"worst {worst['pp']:.3f} px", worst["pp"] <= 2),
        ("k1 where the field of view is wide (> 30 deg)", "within 0.01", f"worst {worst['k1']:.4f}",
         worst["k1"] <= 0.01),
        ("unit scale", "within 0.05 %", f"worst {worst['scale']:.4f} %", worst["scale"] <= 0.05),
        ("tilt offset and axis errors", "within 0.02 deg", f"worst {worst['axis']:.4f} deg", worst["axis"] <= 0.02),
        ("every error against its standard error", "within 3 SE", f"worst {worst['se']:.1f} SE", worst["se"] <= 3),
        ("held-out aiming error (model_px) at every zoom", "< 0.5 px", f"worst {worst['cv']:.3f} px",
         worst["cv"] < 0.5),
        ("focal length against OpenCV's cv2.detail bundle adjustment (focal per image)", "more accurate",
         f"worst {ours:.4f} % against {worst['cv_f']:.2f} %", ours < worst["cv_f"]),
    ]
    return tables, [{"what": f"selfcal on rendered sweeps: {w}", "target": t, "measured": m, "met": bool(ok)}
                    for w, t, m, ok in checks]


def _headline(case: dict) -> dict:
    """The results the occluder check compares, ``{name: (value, standard error)}``: focal length per zoom step,
    unit scales, tilt offset and the head's errors (the synthetic check's set)."""
    model, he = case["model"], case["report"]["head_errors"]
    out = {f"focal at zoom {st.zoom:g}": (st.fx, st.extra["standard_errors"]["fx"]) for st in model.zoom_table}
    out.update({"pan scale": (model.pan_units.scale_deg_per_unit,
                              model.pan_units.standard_errors["scale_deg_per_unit"]),
                "tilt scale": (model.tilt_units.scale_deg_per_unit,
                               model.tilt_units.standard_errors["scale_deg_per_unit"]),
                "tilt offset": (model.tilt_units.offset_deg, model.tilt_units.standard_errors["offset_deg"]),
                "tilt-axis error": (he["tilt_axis_error_deg"], he["tilt_axis_error_deg_se"]),
                "base roll": (he["base_roll_deg"], he["base_roll_deg_se"])})
    return out


def _occluder_report(clean: dict, occluded: dict) -> tuple[list, list]:
    """The same rendered sweep with moving occluders in a fifth of its frames against the clean one: how far each
    result moved in units of the clean result's standard error."""
    a, b = _headline(clean), _headline(occluded)
    rows, worst = [], (0.0, "")
    for name, (v, se) in a.items():
        moved = abs(b[name][0] - v) / se
        worst = max(worst, (moved, name))
        rows.append([name, f"{v:.6g}", f"{b[name][0]:.6g}", f"{se:.2e}", f"{moved:.2f}"])
    n_occ = len(occluded["truth"].get("render", {}).get("occluded_frames", []))
    table = {"title": f"selfcal on the {clean['photo']} sweep with moving occluders (textured boxes, `synth sweep "
                      f"--occluders {OCCLUDED:g}`) in {n_occ} of its {len(occluded['truth']['frames'])} frames, "
                      f"against the clean sweep ({occluded['report']['inliers']} of "
                      f"{occluded['report']['matches']} matches kept, clean {clean['report']['inliers']} of "
                      f"{clean['report']['matches']})",
             "columns": ["result", "clean", "with occluders", "clean SE", "moved / SE"], "rows": rows}
    target = {"what": "selfcal on rendered sweeps: moving occluders in 20 % of the frames", "target": "result moves "
              "< 1 SE", "measured": f"worst {worst[0]:.2f} SE ({worst[1]})", "met": bool(worst[0] < 1.0)}
    return [table], [target]


if __name__ == "__main__":
    main(run)
