"""Shared benchmark helpers: timing against a baseline in the same run, tables, JSON results.

Protocol: every ``benchmarks/bench_<name>.py`` defines ``run(quick: bool = False) -> dict`` returning::

    {"name": "estimate",
     "tables": [{"title": ..., "columns": [...], "rows": [[...], ...]}],
     "targets": [{"what": ..., "target": ..., "measured": ..., "met": bool}],
     "plots": ["benchmarks/results/estimate_speed.png", ...]}

and ends with ``if __name__ == "__main__": main(run)``. ``quick`` keeps it to seconds (used by tests).
Times are the best of several repeats (the machine is shared and noisy); speed is always reported as
a ratio to a baseline measured in the same run on the same data.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def best_time(fn, *args, repeat: int = 3, min_time: float = 0.0, **kw) -> tuple[float, object]:
    """Best wall time (s) of ``fn(*args, **kw)`` over ``repeat`` runs, and its last return value."""
    best = float("inf")
    out = None
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        out = fn(*args, **kw)
        dt = time.perf_counter() - t0
        best = min(best, dt)
        if min_time and dt > min_time:
            break
    return best, out


def fmt_cell(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, float):
        if v == 0:
            return "0"
        a = abs(v)
        if a >= 1e4 or a < 1e-3:
            return f"{v:.3g}"
        return f"{v:.4g}"
    return str(v)


def table_text(table: dict) -> str:
    """A GitHub-markdown table."""
    cols = table["columns"]
    rows = [[fmt_cell(c) for c in r] for r in table["rows"]]
    lines = [f"**{table['title']}**", "", "| " + " | ".join(cols) + " |",
             "|" + "|".join("---" for _ in cols) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def targets_text(targets: list[dict]) -> str:
    if not targets:
        return ""
    t = {"title": "Targets", "columns": ["what", "target", "measured", "met"],
         "rows": [[x["what"], x["target"], x["measured"], bool(x["met"])] for x in targets]}
    return table_text(t)


def machine() -> dict:
    return {"platform": platform.platform(), "python": platform.python_version(),
            "processor": platform.processor() or platform.machine(), "cpus": os.cpu_count()}


def save(result: dict) -> Path:
    """Write ``result`` as JSON to benchmarks/results/<name>.json and return the path."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"{result['name']}.json"
    result = dict(result, machine=machine(), time=time.strftime("%Y-%m-%d %H:%M:%S"))
    path.write_text(json.dumps(result, indent=2, default=float))
    return path


def report(result: dict) -> str:
    parts = [table_text(t) for t in result.get("tables", [])]
    tt = targets_text(result.get("targets", []))
    if tt:
        parts.append(tt)
    return "\n\n".join(parts)


def main(run) -> None:
    """Command-line entry of one benchmark module: ``python -m benchmarks.bench_x [--quick]``."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="small sizes, seconds not minutes")
    args = ap.parse_args()
    result = run(quick=args.quick)
    print(report(result))
    print(f"\nresults: {save(result)}")
