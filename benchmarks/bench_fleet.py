"""Benchmark of ``ptzcal fleet check``: drift and zoom found against synthetic truth, engine overhead and scaling.

Fleet: ``ptzcal.synth.fleet.make_fleet`` on a real photograph (sf-pair when ../shared/data has it, else the
repository's regression photo), 640x480 frames at f = 700 px, 30 % of the cameras drifted by 0.2..2 degrees,
20 % zoomed by 1..3 %, JPEG quality 90 and sensor noise on every frame, plus broken jobs (missing, corrupt,
blank frames).

Measured in one run on the same jobs:
- accuracy: each drift error (degrees) and zoom ratio error, and their ratios to the reported standard errors
  (the ratio's is in the message);
- the in-process engine (each job detects its two images on two threads);
- the engine's own cost per job: the pool (1 worker) and Dask (1 worker) on N and 2N jobs that fail at once
  (missing files: the same path through check_job, no image work): ``(wall(2N) - wall(N)) / N`` (start-up
  cancels out);
- throughput scaling: the process pool with 1 and 2 workers on the real jobs twice over (2N jobs),
  ``wall(1 worker) / wall(2 workers)``, each engine started first (its workers spawned and warm: a fleet of
  thousands of jobs pays that once); each worker runs on one thread (ptzcal.fleet_worker). The CPU seconds the
  workers used per job (start-up included) tell whether the machine gave them the cores: on a machine shared by
  other users' processes the scaling cannot show;
- Dask: a LocalCluster of 2 worker processes on the same 2N jobs (results compared with in-process).
The load average (1 minute) before and after is in the notes: on a shared machine the ratios are what to read.

Run: ``python -m benchmarks.bench_fleet [--quick]``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import tempfile
import time
from pathlib import Path

from benchmarks.common import main

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT.parent / "shared" / "data"
PHOTOS = [DATA / "sf-pair" / "San_Francisco_2315.jpg", ROOT / "tests" / "regression" / "inputs" / "pair_view1.png"]


def _fleet(folder: Path, quick: bool):
    from ptzcal.io.fleet_files import read_manifest, write_synth_fleet
    from ptzcal.io.images import read_image
    from ptzcal.synth.fleet import make_fleet

    photo = next(p for p in PHOTOS if p.exists())
    fleet = make_fleet(read_image(photo, gray=False), 4 if quick else 10, seed=7, size=(640, 480), focal_px=700.0,
                       broken=1 if quick else 3, zoomed_fraction=0.25 if quick else 0.2)
    paths = write_synth_fleet(folder, fleet)
    return photo, read_manifest(paths["manifest"]), {(t["camera"], t["preset"]): t for t in fleet.truth()}


def _wall(jobs, settings, **engine) -> tuple[float, list[dict]]:
    from ptzcal.fleet import run_checks

    t0 = time.perf_counter()
    rows = list(run_checks(jobs, settings, **engine))
    return time.perf_counter() - t0, rows


_RATIO_SE = re.compile(r"\(ratio [0-9.]+ \+- ([0-9.e+-]+)\)")


def _accuracy(rows, truth) -> dict:
    """Largest drift and zoom ratio errors, and in units of their standard errors; broken jobs reported failed."""
    errs, zs, zoom_errs, zoom_zs, failed_right = [], [], [], [], 0
    for r in rows:
        t = truth[(r["camera"], r["preset"].split("#")[0])]
        if t["broken"]:
            failed_right += r["status"] == "failed"
            continue
        for axis in ("pan", "tilt"):
            e = r[f"{axis}_deg"] - t[f"{axis}_deg"]
            errs.append(abs(e))
            zs.append(abs(e) / r[f"{axis}_se_deg"])
        se = _RATIO_SE.search(r["message"] or "")
        e = abs(r["zoom_ratio"] - t["zoom_ratio"]) if r.get("zoom_ratio") is not None else math.inf
        zoom_errs.append(e)
        zoom_zs.append(e / float(se.group(1)) if se else math.inf)
    broken = sum(1 for t in truth.values() if t["broken"])
    return {"err": max(errs), "z": max(zs), "zoom_err": max(zoom_errs), "zoom_z": max(zoom_zs),
            "zoomed": sum(1 for t in truth.values() if t["zoom_ratio"] != 1.0 and not t["broken"]),
            "failed_right": failed_right, "broken": broken}


def _warm_wall(engine: str, workers: int, jobs, settings) -> tuple[float, list[dict], float]:
    """Wall time and rows of the jobs on an engine already started (its workers spawned and their libraries
    imported by ``2 workers`` jobs that fail at once: a fleet of thousands of jobs pays that once), and the CPU
    seconds its worker processes used from start to close (pool only: NaN for Dask, whose workers are not our
    children)."""
    import resource

    from ptzcal.fleet import open_engine, run_checks
    from ptzcal.io.fleet_files import FleetJob

    def children_cpu():
        r = resource.getrusage(resource.RUSAGE_CHILDREN)
        return r.ru_utime + r.ru_stime

    c0 = children_cpu()
    eng = open_engine(engine, workers)
    try:
        warm = [FleetJob(f"warm{k}", "1", "missing_reference.png", "missing_current.png") for k in range(2 * workers)]
        list(run_checks(warm, settings, engine=eng))
        t0 = time.perf_counter()
        rows = list(run_checks(jobs, settings, engine=eng))
        wall = time.perf_counter() - t0
    finally:
        eng.close()
    return wall, rows, children_cpu() - c0 if engine == "pool" else math.nan


def _overhead(engine: str, n: int) -> float:
    """Seconds the engine adds per job: jobs that fail at once (missing images), N and 2N of them, 1 worker."""
    from ptzcal.fleet import CheckSettings
    from ptzcal.io.fleet_files import FleetJob

    settings = CheckSettings(focal_px=1000.0)
    jobs = [FleetJob(f"t{k}", "1", "missing_reference.png", "missing_current.png") for k in range(2 * n)]
    w_n, _ = _wall(jobs[:n], settings, engine=engine, workers=1)
    w_2n, _ = _wall(jobs, settings, engine=engine, workers=1)
    return (w_2n - w_n) / n


def _doubled(jobs):
    return jobs + [dataclasses.replace(j, preset=f"{j.preset}#2") for j in jobs]


def _engines(jobs, settings, n_trivial: int) -> dict:
    """Wall times and rows of every engine on the same jobs (the in-process engine on them once, the others on
    them twice over) and the engines' own cost per job."""
    out = {}
    out["in"], out["rows_in"] = _wall(jobs, settings, engine="inprocess")
    both = _doubled(jobs)
    out["w1"], out["rows_1"], out["cpu1"] = _warm_wall("pool", 1, both, settings)
    out["w2"], out["rows_2"], out["cpu2"] = _warm_wall("pool", 2, both, settings)
    out["overhead"] = _overhead("pool", n_trivial)
    try:
        out["wd"], out["rows_d"], _ = _warm_wall("dask", 2, both, settings)
        out["overhead_dask"] = _overhead("dask", n_trivial)
    except Exception as exc:  # noqa: BLE001 - dask is an optional extra
        out["wd"], out["rows_d"], out["overhead_dask"] = math.nan, None, math.nan
        print(f"dask not measured: {exc}")
    return out


def _same(e: dict) -> tuple[bool, bool]:
    key = lambda r: (r["camera"], r["preset"])  # noqa: E731
    same_pool = sorted(e["rows_2"], key=key) == sorted(e["rows_1"], key=key)
    same_inproc = sorted(e["rows_in"], key=key) == sorted((r for r in e["rows_1"] if "#" not in r["preset"]), key=key)
    same_dask = e["rows_d"] is not None and sorted(e["rows_d"], key=key) == sorted(e["rows_1"], key=key)
    return same_pool and same_inproc, same_dask


def run(quick: bool = False) -> dict:
    from ptzcal.fleet import CheckSettings

    settings = CheckSettings()
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        photo, jobs, truth = _fleet(Path(tmp), quick)
        e = _engines(jobs, settings, 40 if quick else 200)
    load_after = os.getloadavg()[0]
    same_pool, same_dask = _same(e)
    acc = _accuracy(e["rows_in"], truth)
    scaling = e["w1"] / e["w2"]
    n = 2 * len(jobs)
    wd = e["wd"]
    tables = [{"title": f"Fleet drift check, {len(jobs)} jobs ({acc['broken']} broken, {acc['zoomed']} zoomed) of "
                        f"640x480 frames rendered from {photo.name}; engines on {n} jobs; load average "
                        f"{load_before:.1f} before, {load_after:.1f} after",
               "columns": ["engine", "workers", "wall s", "jobs/s", "vs 1 worker", "worker CPU s per job"],
               "rows": [["in-process (2 threads per job; twice its time on the jobs once)", 1, 2 * e["in"],
                         n / (2 * e["in"]), e["w1"] / (2 * e["in"]), ""],
                        ["process pool (1 thread per worker), started", 1, e["w1"], n / e["w1"], 1.0, e["cpu1"] / n],
                        ["process pool (1 thread per worker), started", 2, e["w2"], n / e["w2"], scaling,
                         e["cpu2"] / n],
                        ["Dask LocalCluster (1 thread per worker), started", 2, wd, n / wd if wd == wd else math.nan,
                         e["w1"] / wd if wd == wd else math.nan, ""]]}]
    targets = [
        {"what": "largest drift error (pan or tilt)", "target": "<= 0.01 deg", "measured": f"{acc['err']:.5f} deg",
         "met": acc["err"] <= 0.01},
        {"what": "largest drift error / its standard error", "target": "<= 3", "measured": f"{acc['z']:.2f}",
         "met": acc["z"] <= 3},
        {"what": "largest zoom ratio error (zooms of 1..3 %)", "target": "<= 3e-4",
         "measured": f"{acc['zoom_err']:.1e}", "met": acc["zoom_err"] <= 3e-4},
        {"what": "largest zoom ratio error / its standard error", "target": "<= 3", "measured": f"{acc['zoom_z']:.2f}",
         "met": acc["zoom_z"] <= 3},
        {"what": "broken jobs reported failed, the rest finished", "target": f"{acc['broken']} of {acc['broken']}",
         "measured": f"{acc['failed_right']} of {acc['broken']}", "met": acc["failed_right"] == acc["broken"]},
        {"what": "throughput, 2 workers vs 1 (2-core machine)", "target": ">= 1.7x", "measured": f"{scaling:.2f}x",
         "met": scaling >= 1.7},
        {"what": "engine overhead per job (process pool)", "target": "<= 50 ms",
         "measured": f"{e['overhead'] * 1e3:.1f} ms", "met": e["overhead"] <= 0.05},
        {"what": "engine overhead per job (Dask LocalCluster)", "target": "<= 50 ms",
         "measured": f"{e['overhead_dask'] * 1e3:.1f} ms", "met": e["overhead_dask"] <= 0.05},
        {"what": "identical reports: in-process, pool (1 and 2 workers), Dask", "target": "identical",
         "measured": f"pool {'same' if same_pool else 'DIFFERENT'}, dask "
                     f"{'same' if same_dask else 'DIFFERENT or not run'}",
         "met": same_pool and same_dask},
    ]
    return {"name": "fleet", "tables": tables, "targets": targets, "plots": [],
            "notes": f"mean in-process job {e['in'] / len(jobs) * 1e3:.0f} ms; load average (1 min) "
                     f"{load_before:.1f} before, {load_after:.1f} after, on {os.cpu_count()} cores"}


if __name__ == "__main__":
    main(run)
