"""Benchmark of ``ptzcal pan``: default (coarse-to-fine) and ``--features sift`` against OpenCV's Stitcher.

Pairs: 1280x960 centre crops of four real photographs, each seen by a virtual camera with f = 1100 px half-way
between two poses a known pan and tilt apart (4 moves: 16 pairs); both views rendered from the crop with the
exact ``K R K^-1`` and the same Lanczos-4 interpolation (``ptzcal.synth.pair.render_views``). Accuracy against
that truth: pan/tilt errors with K known (degrees), and self-calibrated: the angle of ``R_est^T R_true`` and the
focal error (% of f). OpenCV: ``cv2.Stitcher_create(cv2.Stitcher_PANORAMA)``, ``estimateTransform``,
``cameras()``; its focal is in work-scale pixels, rescaled by ``workScale()``; its camera R is
camera-to-panorama, so ``R12 = R_2^T R_1`` (benchmarks/stitcher_pair.py).

The Stitcher's accuracy is that of its whole-process run (what a user gets, and deterministic): in one process
its result depends on the state of OpenCV's random generator left by earlier calls (its focal on one pair varied
from 1098.3 to 1099.4 px over four calls in a row), which made the ratio to ptzcal a draw of that state.

Times, in the same run, interleaved pair by pair, best of 3 (``--quick``: 1; ``--features sift``, the slow
reference, best of 1), with the 1-minute load average of the machine when the pair started:
- in-process: the library call on images already in memory (``estimate_rotation``; the Stitcher's
  ``estimateTransform``);
- whole process: what a user runs, ``python -m ptzcal pan A.png B.png --tilt T --format json`` against
  ``python benchmarks/stitcher_pair.py A.png B.png`` (interpreter start, imports, reading the PNGs included).
  ptzcal runs with its modules' bytecode compiled beforehand (``PYTHONPYCACHEPREFIX`` in a temporary folder,
  ``PYTHONDONTWRITEBYTECODE`` unset), as an installed package has it: compiling its sources on every run cost
  about 50 ms, which no user pays.
Real pairs from ../shared/data (no truth): sf-pair and panorama-outdoor1 1-2 / 2-3 must be estimated and
alcatraz refused (the camera moved), by both pipelines; the table shows what each returned and which path ran.
Standard errors (full run: 24 pairs, ``--quick``: 6): pairs of random moves (pan 2..12 deg either way, tilt -5..5,
first tilt -10..10) over the four photographs, default pipeline; each error in units of its reported standard error
(z), K known and self-calibrated; honest errors give an RMS z near 1 (the errors are mostly the scene's own, so a
Monte Carlo over pixel noise alone would not test them).
The import check runs the default ``pan`` once under ``python -X importtime`` and counts scipy modules.

Run: ``python -m benchmarks.bench_pan [--quick]``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.common import best_time, main

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT.parent / "shared" / "data"
PHOTOS = [("sf-pair", "San_Francisco_2315.jpg"), ("alcatraz-pair", "alcatraz1.jpg"),
          ("panorama-outdoor1", "img2.jpg"), ("merton1", "images", "001.jpg")]
MOVES = [(5.0, 0.0, 0.0), (-10.0, 3.0, 10.0), (2.0, -6.0, 0.0), (15.0, 5.0, -10.0)]  # pan, tilt, first tilt (deg)
REAL = [("sf-pair", "San_Francisco_2315.jpg", "San_Francisco_2316.jpg", "estimated"),
        ("panorama-outdoor1", "img1.jpg", "img2.jpg", "estimated"),
        ("panorama-outdoor1", "img2.jpg", "img3.jpg", "estimated"),
        ("alcatraz-pair", "alcatraz1.jpg", "alcatraz2.jpg", "refused")]
F = 1100.0
W, H = 1280, 960
STITCHER = Path(__file__).resolve().parent / "stitcher_pair.py"


def _pairs(quick: bool, folder: Path):
    import cv2

    from ptzcal.io.images import read_image
    from ptzcal.synth.pair import crop_resize, render_views

    out = []
    photos = [p for p in PHOTOS if DATA.joinpath(*p).exists()]
    for k, parts in enumerate(photos[:2] if quick else photos):
        color = crop_resize(cv2.imread(str(DATA.joinpath(*parts))), W, H)
        for m, (pan, tilt, t1) in enumerate(MOVES[k % 2::2] if quick else MOVES):
            v1, v2, truth = render_views(color, np.radians(pan), np.radians(tilt), F, np.radians(t1))
            files = [folder / f"{parts[0]}_{m}_{v}.png" for v in (1, 2)]
            for f, v in zip(files, (v1, v2), strict=True):
                cv2.imwrite(str(f), v)
            # gray as the CLI reads the PNGs (cv2.imread's conversion differs from cvtColor in the last bit)
            out.append(dict(name=f"{parts[0]} pan {pan:+g} tilt {tilt:+g} from {t1:+g}", img1=v1, img2=v2,
                            gray1=read_image(files[0]), gray2=read_image(files[1]),
                            files=files, pan=pan, tilt=tilt, tilt1_deg=t1, tilt1=np.radians(t1), R=truth["R12"]))
    return out


def _stitcher(img1, img2):
    sys.path.insert(0, str(STITCHER.parent))
    from stitcher_pair import stitcher_rotation

    return stitcher_rotation(img1, img2)


def _errors(p, R12, focal=None):
    from ptzcal.geometry.rotation_fit import head_angles_from_rotation, rotation_angle_between

    pan, tilt, _ = np.degrees(head_angles_from_rotation(R12, p["tilt1"]))
    return {"pan": abs(pan - p["pan"]), "tilt": abs(tilt - p["tilt"]),
            "angle": np.degrees(rotation_angle_between(R12, p["R"])),
            "focal_pct": None if focal is None else abs(focal - F) / F * 100}


#: PYTHONPYCACHEPREFIX of the timed processes: a folder run() makes (not the import: bench_rotation_sweep imports
#: this module) and removes when it is done
_PYCACHE: str | None = None


def _env():
    if _PYCACHE is None:
        raise RuntimeError("bench_pan's processes run inside run(), which makes their bytecode folder")
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env["PYTHONPYCACHEPREFIX"] = _PYCACHE  # compiled once, as an installed package is
    return env


def _compile_once() -> None:
    """Bytecode of ptzcal into the benchmark's cache folder, before any timed run."""
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(ROOT / "ptzcal")], env=_env(), cwd=ROOT,
                   capture_output=True, check=True, timeout=300)


def _run(argv) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True, env=_env(), cwd=ROOT, timeout=300)
    return time.perf_counter() - t0, proc


def _pan_argv(a, b, tilt_deg=0.0, features=None):
    argv = [sys.executable, "-m", "ptzcal", "pan", str(a), str(b), "--tilt", repr(float(tilt_deg)), "--format", "json"]
    return argv + (["--features", features] if features else [])


def _whole(argvs: dict, rep: int, reps: dict | None = None) -> dict:
    """Best whole-process time of each command line, the commands interleaved in each repeat (``reps``: fewer
    repeats for some)."""
    best = {k: np.inf for k in argvs}
    last = {}
    for r in range(rep):
        for k, argv in argvs.items():
            if r >= (reps or {}).get(k, rep):
                continue
            dt, proc = _run(argv)
            best[k] = min(best[k], dt)
            last[k] = proc
    return {k: (best[k], last[k]) for k in argvs}


def _one_pair(p, rep):
    from ptzcal.features import estimate_rotation

    t = {}
    t["known"], fk = best_time(estimate_rotation, p["gray1"], p["gray2"], focal_px=F, tilt1=p["tilt1"], repeat=rep)
    t["default"], fd = best_time(estimate_rotation, p["gray1"], p["gray2"], tilt1=p["tilt1"], repeat=rep)
    t["sift"], fs = best_time(estimate_rotation, p["gray1"], p["gray2"], tilt1=p["tilt1"], features="sift",
                              repeat=1)
    t["stitcher"], _ = best_time(_stitcher, p["img1"], p["img2"], repeat=rep)
    whole = _whole({"default": _pan_argv(*p["files"], p["tilt1_deg"]),
                    "sift": _pan_argv(*p["files"], p["tilt1_deg"], "sift"),
                    "stitcher": [sys.executable, str(STITCHER), *map(str, p["files"])]}, rep, {"sift": 1})
    for k, (_, proc) in whole.items():
        if proc.returncode != 0:
            raise RuntimeError(f"{k} on {p['name']} failed: {proc.stderr.strip()[-300:]}")
    cli = json.loads(whole["default"][1].stdout)
    if abs(cli["pan_deg"] - fd.pan_deg) > 1e-9 or abs(cli["focal_px"] - fd.focal_px) > 1e-6:
        raise RuntimeError(f"CLI and library disagree on {p['name']}: {cli['pan_deg']} vs {fd.pan_deg}")
    cv = json.loads(whole["stitcher"][1].stdout)  # the whole-process result: deterministic (module docstring)
    e = {"known": _errors(p, fk.R12), "default": _errors(p, fd.R12, fd.focal_px),
         "sift": _errors(p, fs.R12, fs.focal_px),
         "stitcher": _errors(p, np.asarray(cv["R12"]), cv["focal"]) if cv else None}
    return t, {k: v[0] for k, v in whole.items()}, e, fd


def _real(rep: int) -> list:
    rows = []
    for folder, a, b, expect in REAL:
        if not (DATA / folder / a).exists():
            continue
        fa, fb = DATA / folder / a, DATA / folder / b
        whole = _whole({"default": _pan_argv(fa, fb) + ["--model", "full"],
                        "sift": _pan_argv(fa, fb, 0.0, "sift") + ["--model", "full"],
                        "stitcher": [sys.executable, str(STITCHER), str(fa), str(fb)]}, rep)
        row = [f"{folder} {a} {b} (expect: {expect})"]
        for k in ("default", "sift", "stitcher"):
            dt, proc = whole[k]
            row += [dt, _summary(k, proc)]
        rows.append(row)
    return rows


def _summary(kind: str, proc) -> str:
    from ptzcal.geometry.rotations import rotvec_from_rotation

    if proc.returncode != 0:
        return "refused: " + (proc.stderr.strip().splitlines() or ["?"])[-1][:90]
    d = json.loads(proc.stdout)
    if kind == "stitcher":
        if d is None:
            return "failed (status != OK)"
        angle = np.degrees(np.linalg.norm(rotvec_from_rotation(np.asarray(d["R12"]))))
        return f"angle {angle:.3f} deg, f {d['focal']:.1f} px"
    angle = np.degrees(np.linalg.norm(np.radians([d["pan_deg"], d["tilt_deg"], d.get("roll_deg", 0.0)])))
    path = d.get("features", "?")
    return f"angle {angle:.3f} deg, f {d['focal_px']:.1f} px, {d['inliers']} inliers, RMS {d['rms_px']:.2f} px ({path})"


def _se_check(quick: bool) -> list:
    """RMS and largest |error / standard error| of pan, tilt (K known, self-calibrated) and focal over random moves
    (:func:`ptzcal.synth.pair.pan_monte_carlo`)."""
    import cv2

    from ptzcal.synth.pair import crop_resize, pan_monte_carlo

    photos = [cv2.cvtColor(crop_resize(cv2.imread(str(DATA.joinpath(*p))), W, H), cv2.COLOR_BGR2GRAY)
              for p in PHOTOS if DATA.joinpath(*p).exists()]
    mc = pan_monte_carlo(photos, 6 if quick else 24, F, np.random.default_rng(16))
    rms, worst = mc.rms(), mc.worst()
    return [[name, len(v), rms[name], worst[name]] for name, v in mc.z.items()]


def _scipy_imports(p) -> tuple[int, float]:
    """scipy modules imported by one default ``pan`` run, and the total import time (s), from -X importtime."""
    argv = [sys.executable, "-X", "importtime", *_pan_argv(*p["files"], p["tilt1_deg"])[1:]]
    _, proc = _run(argv)
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("import time:") and "|" in ln]
    scipy = [ln for ln in lines if ln.split("|")[-1].strip().startswith("scipy")]
    top = [ln for ln in lines if not ln.split("|")[-1].startswith("  ")]   # top-level imports (not nested)
    total = sum(int(ln.split("|")[1]) for ln in top[1:]) / 1e6
    return len(scipy), total


def run(quick: bool = False) -> dict:
    global _PYCACHE
    with tempfile.TemporaryDirectory(prefix="ptzcal-bench-pyc-") as pycache:
        _PYCACHE = pycache
        try:
            return _measure(quick)
        finally:
            _PYCACHE = None


def _measure(quick: bool) -> dict:
    import cv2

    cv2.setNumThreads(2)
    rep = 1 if quick else 3  # best of 3 (benchmarks/common.py): the machine is shared with other jobs
    _compile_once()
    with tempfile.TemporaryDirectory() as tmp:
        pairs = _pairs(quick, Path(tmp))
        acc, spd = [], []
        for p in pairs:
            load = os.getloadavg()[0]
            t, whole, e, fd = _one_pair(p, rep)
            ed, es, ec = e["default"], e["sift"], e["stitcher"]
            se_angle = float(np.degrees(np.hypot(fd.images[1].pan_se, fd.images[1].tilt_se)))
            acc.append([p["name"], e["known"]["pan"], e["known"]["tilt"], ed["angle"], ed["focal_pct"], es["angle"],
                        es["focal_pct"], ec["angle"] if ec else "failed", ec["focal_pct"] if ec else "failed",
                        ec["angle"] / ed["angle"] if ec else "-", ec["focal_pct"] / ed["focal_pct"] if ec else "-",
                        se_angle, ec["angle"] / se_angle if ec else "-"])
            spd.append([p["name"], whole["default"], whole["sift"], whole["stitcher"],
                        whole["default"] / whole["stitcher"], t["default"], t["known"], t["sift"], t["stitcher"],
                        fd.inliers, load])
        n_scipy, import_s = _scipy_imports(pairs[0])
    real = _real(1 if quick else 2)
    return _result(acc, spd, real, n_scipy, import_s, _se_check(quick))


def _result(acc, spd, real, n_scipy, import_s, se_rows) -> dict:
    col = np.array([[np.nan if isinstance(v, str) else v for v in r[1:]] for r in acc], dtype=float)
    tim = np.array([r[1:] for r in spd], dtype=float)
    known = float(np.nanmax(col[:, :2]))
    focal = float(np.nanmax(col[:, 3]))
    ratio_angle = float(np.nanmin(col[:, 8]))
    ratio_focal = float(np.nanmin(col[:, 9]))
    ok = np.isfinite(col[:, 6])  # pairs the Stitcher estimated
    ratio_rms = float(np.sqrt(np.mean(col[ok, 6] ** 2) / np.mean(col[ok, 2] ** 2)))
    ratio_se = float(np.nanmin(col[:, 11]))
    z_angle = float(np.sqrt(np.mean((col[:, 2] / col[:, 10]) ** 2)))
    whole_ratio = tim[:, 3]
    in_proc = tim[:, 4]
    refusals_ok = all(("refused" in r[2]) == ("expect: refused" in r[0]) and ("refused" in r[4]) ==
                      ("expect: refused" in r[0]) for r in real)
    return {
        "name": "pan",
        "tables": [
            {"title": "Accuracy on rendered 1280x960 pairs (f 1100 px): absolute errors, degrees and % of f; "
                      "angle = rotation error, self-calibrated",
             "columns": ["pair", "default, K known: pan", "tilt", "default: angle", "default: f %", "--features sift: "
                         "angle", "sift: f %", "Stitcher angle", "Stitcher f %", "Stitcher / default (angle)",
                         "(focal)", "default: expected angle error sqrt(SE_pan^2 + SE_tilt^2)",
                         "Stitcher angle / that"],
             "rows": acc},
            {"title": "Time per pair (s, best of 3, --features sift best of 1, interleaved; 2-core machine, load "
                      "average when the pair started)",
             "columns": ["pair", "whole process: default", "--features sift", "Stitcher", "default / Stitcher",
                         "in-process: default", "default, K known", "--features sift", "Stitcher", "inliers",
                         "load average"],
             "rows": spd},
            {"title": "Real pairs (no truth; whole process, s, best of 2, --model full)",
             "columns": ["pair", "default (s)", "default result", "--features sift (s)", "sift result",
                         "Stitcher (s)", "Stitcher result"], "rows": real},
            {"title": "Standard errors of the default pipeline: error / reported SE over pairs of random moves",
             "columns": ["parameter", "pairs", "RMS of error / SE", "largest |error / SE|"], "rows": se_rows},
            {"title": "Imports of one default pan run (python -X importtime)",
             "columns": ["scipy modules imported", "all imports (s)"], "rows": [[n_scipy, import_s]]},
        ],
        "targets": [
            {"what": "whole process on a 1280x960 pair: default / Stitcher (median over pairs; max in brackets)",
             "target": "<= 1.5 (goal < 1)",
             "measured": f"{np.median(whole_ratio):.2f} ({np.max(whole_ratio):.2f})",
             "met": bool(np.median(whole_ratio) <= 1.5)},
            {"what": "in-process default, self-calibrated (median over pairs; max in brackets), s",
             "target": "<= 0.2", "measured": f"{np.median(in_proc):.3f} ({np.max(in_proc):.3f})",
             "met": bool(np.median(in_proc) <= 0.2)},
            {"what": "1-minute load average of the machine during the pairs (median; max in brackets)",
             "target": "reported", "measured": f"{np.median(tim[:, 9]):.1f} ({np.max(tim[:, 9]):.1f})", "met": True},
            {"what": "K known: max pan/tilt error (deg)", "target": "<= 0.001", "measured": known,
             "met": known <= 0.001},
            {"what": "self-calibrated focal: max error (%)", "target": "<= 0.05", "measured": focal,
             "met": focal <= 0.05},
            {"what": "Stitcher rotation error / default's, worst pair", "target": ">= 30", "measured": ratio_angle,
             "met": ratio_angle >= 30},
            {"what": "Stitcher rotation error / default's, RMS over the pairs (the row above in the mean: the worst "
                     "pair's ratio is that of two random errors)", "target": ">= 30", "measured": ratio_rms,
             "met": ratio_rms >= 30},
            {"what": "Stitcher rotation error / the default's expected one (sqrt(SE_pan^2 + SE_tilt^2), "
                     "self-calibrated), worst pair", "target": "reported", "measured": ratio_se, "met": True},
            {"what": "default's rotation error / its expected one, RMS over the pairs (about 1 when the SEs are "
                     "honest; the angle is the norm of two errors)", "target": "reported", "measured": z_angle,
             "met": True},
            {"what": "Stitcher focal error / default's, worst pair", "target": "reported", "measured": ratio_focal,
             "met": True},
            {"what": "real pairs: sf-pair, panorama-outdoor1 estimated, alcatraz refused (default and sift)",
             "target": "all", "measured": refusals_ok, "met": refusals_ok},
            {"what": "standard errors honest: RMS of error / SE over random moves, every parameter (largest)",
             "target": "0.5 .. 1.5",
             "measured": f"{min(r[2] for r in se_rows):.2f} .. {max(r[2] for r in se_rows):.2f}",
             "met": bool(all(0.5 <= r[2] <= 1.5 for r in se_rows))},
            {"what": "default pan imports no scipy module", "target": "0", "measured": n_scipy, "met": n_scipy == 0},
        ],
    }


if __name__ == "__main__":
    main(run)
