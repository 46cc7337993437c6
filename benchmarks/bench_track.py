"""Benchmark of ``ptzcal track`` on rendered videos of a real photograph, against reading the video alone (the floor)
and against running ``ptzcal pan`` on every pair of consecutive frames (the baseline).

Videos (``ptzcal.synth.video.write_video``, 1280x720, MPEG-4 of JPEG-90 frames; ``--quick``: 640x360, 150 frames):
- ``return``: a generated pan/tilt/zoom path (pan +-20 deg, tilt +-5, zoom 1.6x) that comes back to its start, with
  moving textured occluders on 20 % of the image and a cut to another scene (frames 600..614);
- ``clean``: the same path without occluders or cut (the occluders' effect is the difference between the two,
  compared with the standard errors);
- ``basketball``: the first 100 rows of the UBC basketball PTZ trajectory (seq1, interpolated to every frame: 80 deg
  of pan without coming back);
- ``sweep``: a generated pan of 120 deg at a 32 deg field of view (focal 2200 px, zoom 1.3x) that does not come back
  (``--quick``: 40 deg in 150 frames at 1100 px): no loop closure, the keyframe-to-keyframe errors add up.
Accuracy against the truth CSV: per-frame pan/tilt error (median, worst; lost frames excluded and counted), focal
error (%), the error at the last frame (drift: the ``return`` path ends where it started), and the errors over
their standard errors. Speed, whole process: ``python -m ptzcal track VIDEO ... -o track.csv --quiet`` (decoding
included) against ``python -c`` reading every frame with cv2.VideoCapture and converting it to gray (the floor),
best of 2 (``--quick``: 1); the baseline is ``ptzcal pan --zoom-changed`` (``estimate_zoom_rotation``, a focal per
frame: the frames zoom) on 20 pairs of consecutive frames (``motion="full"``: the frames are tilted), in process
(so it is generous to the baseline: no interpreter start, no decoding). The windowed refinement of the keyframes:
the same videos tracked in process with ``window_keyframes=0`` (each keyframe posed by its one fit against the
previous one) against the default, same run.

Run: ``python -m benchmarks.bench_track [--quick]``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.common import main

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT.parent / "shared" / "data"
PHOTO = DATA / "sf-pair" / "San_Francisco_2315.jpg"
BASKETBALL = DATA / "ptz-basketball" / "seq1.txt"
FLOOR = ("import sys, cv2\ncap = cv2.VideoCapture(sys.argv[1]); n = 0\nwhile True:\n    ok, f = cap.read()\n"
         "    if not ok: break\n    g = cv2.cvtColor(f, cv2.COLOR_BGR2GRAY); n += 1\nprint(n)\n")


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _best(argv, rep):
    best, proc = np.inf, None
    for _ in range(rep):
        t0 = time.perf_counter()
        proc = subprocess.run(argv, capture_output=True, text=True, env=_env(), cwd=ROOT, timeout=3600)
        best = min(best, time.perf_counter() - t0)
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(map(str, argv[:4]))} failed: {proc.stderr.strip()[-300:]}")
    return best, proc


def _videos(quick: bool, folder: Path) -> list[dict]:
    import cv2

    from ptzcal.synth.video import write_video

    photo = cv2.imread(str(PHOTO))
    size, n, f0 = ((640, 360), 150, 550.0) if quick else ((1280, 720), 1000, 1100.0)
    cut = (int(0.6 * n), int(0.6 * n) + 14)
    specs = [("return", dict(occluded=0.2, cuts=(cut,))), ("clean", dict())]
    if BASKETBALL.exists() and not quick:
        specs.append(("basketball", dict(trajectory_file=str(BASKETBALL), step=10)))
    specs.append(("sweep", dict(pan_sweep_deg=40.0, tilt_amplitude_deg=2.0, zoom_ratio=1.3) if quick else
                  dict(pan_sweep_deg=120.0, tilt_amplitude_deg=3.0, zoom_ratio=1.3, focal_px=2200.0)))
    out = []
    for name, kw in specs:
        video, truth = folder / f"{name}.mp4", folder / f"{name}.csv"
        summary = write_video(photo, str(video), str(truth), size=size, n_frames=n, seed=1, **{"focal_px": f0, **kw})
        out.append(dict(name=name, video=video, truth=truth, summary=summary, cut=kw.get("cuts", ())))
    return out


def _track(v, rep, folder):
    first = v["summary"]["first"]
    out = folder / f"{v['name']}_track.csv"
    argv = [sys.executable, "-m", "ptzcal", "track", str(v["video"]), "--focal", repr(first["focal_px"]),
            "--start-pan", repr(first["pan_deg"]), "--start-tilt", repr(first["tilt_deg"]), "-o", str(out), "--quiet",
            "--format", "json"]
    t, _ = _best(argv, rep)
    t_floor, proc = _best([sys.executable, "-c", FLOOR, str(v["video"])], rep)
    return t, t_floor, int(proc.stdout.strip()), out


def _unrefined(v, folder) -> Path:
    """The video tracked in process without the windowed refinement (``window_keyframes=0``): the track CSV."""
    from ptzcal.io.track_csv import write_track_csv
    from ptzcal.tracking import Tracker, open_frames

    first = v["summary"]["first"]
    frames, fps, _, _ = open_frames(str(v["video"]), gray=True)
    tracker = Tracker(first["focal_px"], None, first["pan_deg"], first["tilt_deg"], fps, window_keyframes=0)
    out = folder / f"{v['name']}_unrefined.csv"
    write_track_csv(str(out), [tracker.push(f).row() for f in frames])
    return out


def _accuracy(track_csv, truth_csv):
    from ptzcal.io.track_csv import read_track_csv

    rows, truth = read_track_csv(track_csv), read_track_csv(truth_csv)
    pan = np.array([r["pan_deg"] - t["pan_deg"] for r, t in zip(rows, truth, strict=True)])
    tilt = np.array([r["tilt_deg"] - t["tilt_deg"] for r, t in zip(rows, truth, strict=True)])
    focal = np.array([r["focal_px"] / t["focal_px"] - 1 for r, t in zip(rows, truth, strict=True)]) * 100
    lost = np.array([r["status"] == "lost" for r in rows])
    truth_lost = np.array([t["status"] == "lost" for t in truth])
    err = np.maximum(np.abs(pan), np.abs(tilt))
    ok = ~lost
    se = np.array([[r["pan_se_deg"], r["tilt_se_deg"]] for r in rows])
    z = np.abs(np.c_[pan, tilt][ok][1:]) / se[ok][1:]
    return {"median": float(np.median(err[ok])), "worst": float(np.max(err[ok])), "last": float(err[-1]),
            "focal_median": float(np.median(np.abs(focal[ok]))), "focal_worst": float(np.max(np.abs(focal[ok]))),
            "lost": int(lost.sum()), "lost_right": bool(np.array_equal(lost, truth_lost)),
            "z_rms": float(np.sqrt(np.mean(z ** 2))), "rows": rows,
            "statuses": {s: sum(r["status"] == s for r in rows) for s in ("keyframe", "relocalized")}}


def _occluder_effect(a, b) -> tuple[float, float]:
    """Median |difference| / combined SE between two tracks of one path, and the fraction of frames under 3."""
    z = []
    for r, q in zip(a, b, strict=True):
        if r["status"] == "lost" or q["status"] == "lost" or r["frame"] == 0:
            continue
        for k in ("pan", "tilt"):
            z.append(abs(r[f"{k}_deg"] - q[f"{k}_deg"]) / np.hypot(r[f"{k}_se_deg"], q[f"{k}_se_deg"]))
    z = np.array(z)
    return float(np.median(z)), float(np.mean(z < 3))


def _pan_baseline(v, n_pairs=20) -> float:
    """Seconds per pair of ``estimate_zoom_rotation`` (``ptzcal pan --zoom-changed``: the frames zoom, and a single
    focal length leaves 1.5 px RMS on the quick video) on consecutive frames."""
    import cv2

    from ptzcal.zoom_pan import estimate_zoom_rotation

    cap = cv2.VideoCapture(str(v["video"]))
    frames = [cap.read()[1] for _ in range(n_pairs + 1)]
    cap.release()
    import warnings

    from ptzcal.errors import PtzcalError, PtzcalWarning

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PtzcalWarning)  # a pair 0.1 deg apart hardly shows its focal lengths
        for a, b in zip(frames[:-1], frames[1:], strict=True):
            try:
                estimate_zoom_rotation(a, b, motion="full")  # any rotation: the frames are tilted, not level
            except PtzcalError:  # a refused pair (e.g. focal lengths not determined 0.1 deg apart) took its time too
                pass
    return (time.perf_counter() - t0) / n_pairs


def run(quick: bool = False) -> dict:
    rep = 1 if quick else 2
    rows_acc, rows_speed, rows_window, acc = [], [], [], {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        videos = _videos(quick, folder)
        t_pan = _pan_baseline(videos[1])  # the clean video: pan refuses pairs with moving occluders (parallax)
        for v in videos:
            t, t_floor, n, out = _track(v, rep, folder)
            a = acc[v["name"]] = _accuracy(out, v["truth"])
            rows_acc.append([v["name"], n, a["median"], a["worst"], a["last"], a["focal_median"], a["focal_worst"],
                             a["z_rms"], a["lost"], a["lost_right"], a["statuses"]["keyframe"],
                             a["statuses"]["relocalized"]])
            rows_speed.append([v["name"], n, n / t, n / t_floor, t / t_floor, 1 / t_pan, (n / t) * t_pan])
            b = _accuracy(_unrefined(v, folder), v["truth"])
            rows_window.append([v["name"]] + [f"{b[k]:.3g} -> {a[k]:.3g}" for k in
                                              ("median", "worst", "last", "focal_median", "z_rms")])
    occ = _occluder_effect(acc["return"]["rows"], acc["clean"]["rows"])
    out = _result(rows_acc, rows_speed, acc, occ, quick)
    out["tables"].insert(1, {"title": "Windowed refinement of the keyframes: without (window_keyframes=0) -> with "
                                      "(the default), same run", "rows": rows_window,
                             "columns": ["video", "pan/tilt median", "worst", "last frame", "focal median %",
                                         "error / SE (RMS)"]})
    return out


def _result(rows_acc, rows_speed, acc, occ, quick) -> dict:
    fps = min(r[2] for r in rows_speed)
    med = max(a["median"] for a in acc.values())
    worst = max(a["worst"] for a in acc.values())
    fmed = max(a["focal_median"] for a in acc.values())
    drift = acc["return"]["last"]
    z = {name: a["z_rms"] for name, a in acc.items()}
    z_worst = max(z.values(), key=lambda x: abs(np.log(x)))
    return {
        "name": "track",
        "tables": [
            {"title": "Accuracy against the truth (degrees, % of f; lost frames excluded)",
             "columns": ["video", "frames", "pan/tilt median", "worst", "last frame (drift)", "focal median %",
                         "focal worst %", "error / SE (RMS)", "lost", "lost = the cut", "keyframes",
                         "relocalized"], "rows": rows_acc},
            {"title": "Speed, whole process (frames per second; 2-core machine shared with other jobs)",
             "columns": ["video", "frames", "ptzcal track", "reading the video alone (floor)", "track / floor time",
                         "pan on every pair (in-process)", "track / pan"], "rows": rows_speed},
            {"title": "Moving occluders on 20 % of the image: the same path with and without them",
             "columns": ["median |difference| / SE", "fraction of frames within 3 SE"], "rows": [list(occ)]},
        ],
        "targets": [
            {"what": "per-frame pan/tilt error, median (deg)", "target": "<= 0.02", "measured": med,
             "met": med <= 0.02},
            {"what": "per-frame pan/tilt error, worst (deg)", "target": "<= 0.1", "measured": worst,
             "met": worst <= 0.1},
            {"what": "per-frame focal error, median (%)", "target": "<= 0.3", "measured": fmed, "met": fmed <= 0.3},
            {"what": "drift: error at the last frame of the path that returns to its start (deg)",
             "target": "<= 0.05", "measured": drift, "met": drift <= 0.05},
            {"what": "whole process, slowest video (frames per second)", "target": ">= 30 (goal 60)",
             "measured": fps, "met": fps >= 30},
            {"what": "occluders (20 %): median |difference| / SE", "target": "<= 1", "measured": occ[0],
             "met": occ[0] <= 1},
            {"what": "standard errors: RMS error / SE, the video furthest from 1 ("
                     + ", ".join(f"{k} {x:.2f}" for k, x in z.items()) + ")", "target": "0.67 .. 1.5",
             "measured": z_worst, "met": 1 / 1.5 <= z_worst <= 1.5},
            {"what": "the cut is reported lost, nothing else is", "target": "exactly",
             "measured": acc["return"]["lost_right"], "met": acc["return"]["lost_right"]},
        ],
    }


if __name__ == "__main__":
    main(run)
