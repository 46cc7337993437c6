"""Benchmark of ``ptzcal fleet check``: drift found against synthetic truth, engine overhead and scaling.

Fleet: ``ptzcal.synth.fleet.make_fleet`` on a real photograph (sf-pair when ../shared/data has it, else the
repository's regression photo), 640x480 frames at f = 700 px, 30 % of the cameras drifted by 0.2..2 degrees,
JPEG quality 90 and sensor noise on every frame, plus broken jobs (missing, corrupt, blank frames).

Measured in one run on the same jobs:
- accuracy: each drift error (degrees) and its ratio to the reported standard error;
- the in-process time of every job (the work itself);
- the engine's own cost per job: the pool (1 worker) and Dask (1 worker) on N and 2N jobs that fail at once
  (missing files: the same path through check_job, no image work): ``(wall(2N) - wall(N)) / N`` (start-up
  cancels out);
- throughput scaling: the process pool with 1 and 2 workers on the real jobs twice over (2N jobs),
  ``wall(1 worker) / wall(2 workers)``. A job's SIFT runs the two images on two threads, so one worker already
  uses more than one core at times: 2 workers on 2 cores cannot double it;
- Dask: a LocalCluster of 2 worker processes on the same 2N jobs (results compared with in-process).

Run: ``python -m benchmarks.bench_fleet [--quick]``.
"""

from __future__ import annotations

import dataclasses
import math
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
                       broken=1 if quick else 3)
    paths = write_synth_fleet(folder, fleet)
    return photo, read_manifest(paths["manifest"]), {(t["camera"], t["preset"]): t for t in fleet.truth()}


def _wall(jobs, settings, **engine) -> tuple[float, list[dict]]:
    from ptzcal.fleet import run_checks

    t0 = time.perf_counter()
    rows = list(run_checks(jobs, settings, **engine))
    return time.perf_counter() - t0, rows


def _accuracy(rows, truth) -> tuple[float, float, int, int]:
    errs, zs, failed_right = [], [], 0
    for r in rows:
        t = truth[(r["camera"], r["preset"].split("#")[0])]
        if t["broken"]:
            failed_right += r["status"] == "failed"
            continue
        for axis in ("pan", "tilt"):
            e = r[f"{axis}_deg"] - t[f"{axis}_deg"]
            errs.append(abs(e))
            zs.append(abs(e) / r[f"{axis}_se_deg"])
    broken = sum(1 for t in truth.values() if t["broken"])
    return max(errs), max(zs), failed_right, broken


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


def run(quick: bool = False) -> dict:
    from ptzcal.fleet import CheckSettings, check_job

    settings = CheckSettings()
    with tempfile.TemporaryDirectory() as tmp:
        photo, jobs, truth = _fleet(Path(tmp), quick)
        t_in = []
        rows_in = []
        for j in jobs:  # the work itself, one job at a time
            t0 = time.perf_counter()
            rows_in.append(check_job(j, settings))
            t_in.append(time.perf_counter() - t0)
        job_s = sum(t_in) / len(t_in)
        both = _doubled(jobs)
        w1_2n, rows_1 = _wall(both, settings, engine="pool", workers=1)
        w2_2n, rows_2 = _wall(both, settings, engine="pool", workers=2)
        n_trivial = 40 if quick else 200
        overhead = _overhead("pool", n_trivial)
        try:
            wd_2n, rows_d = _wall(both, settings, engine="dask", workers=2)
            overhead_dask = _overhead("dask", n_trivial)
        except Exception as exc:  # noqa: BLE001 - dask is an optional extra
            wd_2n, rows_d, overhead_dask = math.nan, None, math.nan
            print(f"dask not measured: {exc}")
    key = lambda r: (r["camera"], r["preset"])  # noqa: E731
    same_pool = sorted(rows_2, key=key) == sorted(rows_1, key=key)
    same_dask = rows_d is not None and sorted(rows_d, key=key) == sorted(rows_1, key=key)
    same_inproc = sorted(rows_in, key=key) == sorted((r for r in rows_1 if "#" not in r["preset"]), key=key)
    max_err, max_z, failed_right, broken = _accuracy(rows_in, truth)
    scaling = w1_2n / w2_2n
    n = len(both)
    tables = [{"title": f"Fleet drift check, {len(jobs)} jobs ({broken} broken) of 640x480 frames rendered from "
                        f"{photo.name}; engines on {n} jobs",
               "columns": ["engine", "workers", "wall s", "jobs/s", "vs 1 worker"],
               "rows": [["in-process (sum of jobs)", 1, sum(t_in) * 2, 2 * len(jobs) / (2 * sum(t_in)), ""],
                        ["process pool", 1, w1_2n, n / w1_2n, 1.0],
                        ["process pool", 2, w2_2n, n / w2_2n, scaling],
                        ["Dask LocalCluster", 2, wd_2n, n / wd_2n if wd_2n == wd_2n else math.nan,
                         w1_2n / wd_2n if wd_2n == wd_2n else math.nan]]}]
    targets = [
        {"what": "largest drift error (pan or tilt)", "target": "<= 0.01 deg", "measured": f"{max_err:.5f} deg",
         "met": max_err <= 0.01},
        {"what": "largest drift error / its standard error", "target": "<= 3", "measured": f"{max_z:.2f}",
         "met": max_z <= 3},
        {"what": "broken jobs reported failed, the rest finished", "target": f"{broken} of {broken}",
         "measured": f"{failed_right} of {broken}", "met": failed_right == broken},
        {"what": "throughput, 2 workers vs 1 (2-core machine)", "target": ">= 1.7x", "measured": f"{scaling:.2f}x",
         "met": scaling >= 1.7},
        {"what": "engine overhead per job (process pool)", "target": "<= 50 ms", "measured": f"{overhead * 1e3:.1f} ms",
         "met": overhead <= 0.05},
        {"what": "engine overhead per job (Dask LocalCluster)", "target": "<= 50 ms",
         "measured": f"{overhead_dask * 1e3:.1f} ms", "met": overhead_dask <= 0.05},
        {"what": "identical reports: in-process, pool (1 and 2 workers), Dask", "target": "identical",
         "measured": f"pool {'same' if same_pool and same_inproc else 'DIFFERENT'}, dask "
                     f"{'same' if same_dask else 'DIFFERENT or not run'}",
         "met": same_pool and same_inproc and same_dask},
    ]
    return {"name": "fleet", "tables": tables, "targets": targets, "plots": [],
            "notes": f"mean in-process job {job_s * 1e3:.0f} ms"}


if __name__ == "__main__":
    main(run)
