"""Run the benchmarks and write BENCHMARKS.md: ``python -m benchmarks [--quick] [--only NAME ...]``.

Discovers ``benchmarks/bench_*.py`` (the protocol is in :mod:`benchmarks.common`), runs each
``run(quick)`` in turn with its wall time, saves its JSON with :func:`benchmarks.common.save`, then writes
``BENCHMARKS.md`` at the project root from every saved result: the machine, the command that reproduces
the page, the hand-written reading (``benchmarks/reading.md``), every target (met / missed), and each
benchmark's tables and plots (the PNGs are copied to ``docs/img/`` so that the page's pictures are
committed; ``benchmarks/results/`` is not).

A quick run (``--quick``, seconds per benchmark) does not rewrite BENCHMARKS.md unless ``--write`` is given.
"""

from __future__ import annotations

import argparse
import importlib
import json
import shutil
import sys
import time
import traceback
from pathlib import Path

from . import common

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PAGE = ROOT / "BENCHMARKS.md"
READING = HERE / "reading.md"
IMG = ROOT / "docs" / "img"
COMMAND = "python -m benchmarks"


def discover() -> list[str]:
    """Module names (``bench_x``) of every benchmark, sorted."""
    return sorted(p.stem for p in HERE.glob("bench_*.py"))


def _module_name(name: str) -> str:
    return name if name.startswith("bench_") else f"bench_{name}"


def library_versions() -> dict:
    from importlib import metadata

    out = {}
    for mod in ("numpy", "scipy", "cv2"):
        try:
            out[mod] = getattr(importlib.import_module(mod), "__version__", "?")
        except ImportError:  # pragma: no cover - all are dependencies
            out[mod] = "not installed"
    out["click"] = metadata.version("click")
    try:
        import matplotlib

        out["matplotlib"] = matplotlib.__version__
    except ImportError:
        out["matplotlib"] = "not installed (no plots)"
    return out


def run_one(module: str, quick: bool) -> dict:
    """Import ``benchmarks.<module>``, run it, and return its result with ``module``, ``quick``, ``wall_s``.

    A benchmark that raises is recorded with its ``error`` (the last traceback line) instead of stopping the run.
    """
    t0 = time.perf_counter()
    try:
        mod = importlib.import_module(f"{__package__}.{module}")
        result = dict(mod.run(quick=quick))
    except Exception as exc:  # noqa: BLE001 - one broken benchmark must not hide the others
        traceback.print_exc()
        result = {"name": module.removeprefix("bench_"), "tables": [], "targets": [], "plots": [],
                  "error": f"{type(exc).__name__}: {exc}"}
    result.setdefault("tables", [])
    result.setdefault("targets", [])
    result["plots"] = [p for p in result.get("plots", []) if p]
    result.update(module=module, quick=quick, wall_s=time.perf_counter() - t0,
                  libraries=library_versions())
    return result


def load_results(modules: list[str]) -> list[dict]:
    """Saved results (benchmarks/results/*.json) of the given modules, in module order."""
    found: dict[str, dict] = {}
    for p in sorted(common.RESULTS.glob("*.json")):
        try:
            r = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(r, dict) and r.get("module") in modules:
            found[r["module"]] = r
    return [found[m] for m in modules if m in found]


def _copy_plot(rel: str) -> str | None:
    src = ROOT / rel
    if not src.exists():
        return None
    IMG.mkdir(parents=True, exist_ok=True)
    dst = IMG / src.name
    shutil.copyfile(src, dst)
    return str(dst.relative_to(ROOT))


KEPT_NOTE = "*(kept from the previous page: not rerun on this machine)*"


def kept_sections(page: str, names: set[str]) -> tuple[dict[str, str], list[list]]:
    """From the text of an earlier BENCHMARKS.md: the ``## name`` section of each benchmark in ``names`` and
    its rows of the "All targets" table, so that a run of some benchmarks keeps the others' last results
    even where their JSON results (benchmarks/results/, not committed) are not on this machine."""
    sections: dict[str, list[str]] = {}
    rows: list[list] = []
    current = None
    for line in page.splitlines():
        if line.startswith("## "):
            current = line[3:].strip()
            if current in names:
                sections[current] = [line]
            continue
        if current in sections:
            if line.strip() != KEPT_NOTE:  # written again below, once
                sections[current].append(line)
        elif current == "Targets" and line.startswith("| "):
            raw = line.strip()[1:-1].split("|")
            cells = [c.strip() for c in raw]
            if len(cells) >= 5 and cells[0] in names:  # "what" may hold a "|" of its own: |diff|
                rows.append([cells[0], "|".join(raw[1:-3]).strip(), *cells[-3:-1], cells[-1] == "yes"])
    return {k: "\n".join(v).rstrip() for k, v in sections.items()}, rows


def render_page(results: list[dict], previous: str = "", modules: list[str] | None = None) -> str:
    """The text of BENCHMARKS.md from saved results; benchmarks of ``modules`` without a saved result keep
    their section and targets from ``previous`` (the page as it was)."""
    have = {r["module"] for r in results}
    missing = {m.removeprefix("bench_") for m in (modules or []) if m not in have}
    kept, kept_rows = kept_sections(previous, missing) if previous else ({}, [])
    lines = ["# ptzcal benchmarks", ""]
    when = sorted({r.get("time", "?") for r in results})
    quick = [r["name"] for r in results if r.get("quick")]
    lines += [
        "Written by the benchmark runner from the results of "
        f"{', '.join(when[:1] + when[-1:]) if len(when) > 1 else (when[0] if when else 'no run')} "
        "(local time of the machine below). Reproduce every number and picture on this page with:",
        "",
        "```sh",
        "pip install -e '.[bench]'",
        f"{COMMAND}                 # all benchmarks (about 10 minutes on 2 cores), rewrites this page",
        f"{COMMAND} --only estimate # one benchmark; the page keeps the others' last results",
        f"{COMMAND} --quick         # seconds per benchmark, a smoke run (does not rewrite this page)",
        "```",
        "",
        "The real photographs come from `../shared/data` (see its README); benchmarks that need them "
        "report themselves as failed or skipped without it. Speeds are ratios against a baseline timed in the "
        "same run on the same data (best of several repeats: the machine is shared); accuracy is against the "
        "Cramer-Rao bound or a known synthetic truth. A new benchmark is a file `benchmarks/bench_<name>.py` with "
        "`run(quick) -> dict` (the protocol is in `benchmarks/common.py`); the runner finds it. The paragraphs under "
        "*Reading* are written by hand in `benchmarks/reading.md` after a run; everything else is generated.",
        "",
    ]
    if quick:
        lines += [f"**Quick-mode results (small sizes, not representative):** {', '.join(quick)}.", ""]
    m = results[0].get("machine", common.machine()) if results else common.machine()
    libs = results[0].get("libraries", {}) if results else {}
    lines += ["## Machine", "", "| " + " | ".join(list(m) + list(libs)) + " |",
              "|" + "|".join("---" for _ in list(m) + list(libs)) + "|",
              "| " + " | ".join(str(v) for v in list(m.values()) + list(libs.values())) + " |", ""]
    if READING.exists():
        lines += ["## Reading", "", READING.read_text().strip(), ""]
    # every target of every benchmark in one table
    rows = []
    for r in results:
        for t in r.get("targets", []):
            rows.append([r["name"], t["what"], t["target"], t["measured"], bool(t["met"])])
        if r.get("error"):
            rows.append([r["name"], "benchmark ran", "no error", r["error"], False])
    rows += kept_rows
    met = sum(1 for x in rows if x[4])
    lines += ["## Targets", "", f"{met} of {len(rows)} targets met.", "",
              common.table_text({"title": "All targets", "columns": ["benchmark", "what", "target", "measured",
                                                                     "met"], "rows": rows}), ""]
    for r in results:
        lines += [f"## {r['name']}", "",
                  f"`{COMMAND} --only {r['name']}` — `benchmarks/{r['module']}.py`, wall time "
                  f"{common.fmt_cell(float(r.get('wall_s', 0.0)))} s{' (quick)' if r.get('quick') else ''}.", ""]
        if r.get("error"):
            lines += [f"**The benchmark failed:** `{r['error']}`", ""]
        for note in r.get("notes", []) if isinstance(r.get("notes"), list) else [r["notes"]] if r.get("notes") else []:
            lines += [str(note), ""]
        for t in r.get("tables", []):
            lines += [common.table_text(t), ""]
        if r.get("targets"):
            lines += [common.targets_text(r["targets"]), ""]
        for rel in r.get("plots", []):
            img = _copy_plot(rel)
            if img:
                lines += [f"![{Path(rel).stem}]({img})", ""]
    for name in sorted(kept):
        lines += [kept[name].rstrip(), "", KEPT_NOTE, ""]
    return "\n".join(lines).rstrip() + "\n"


def write_page(modules: list[str]) -> Path:
    from ptzcal.io.atomic import write_text

    previous = PAGE.read_text() if PAGE.exists() else ""
    write_text(PAGE, render_page(load_results(modules), previous, modules))
    return PAGE


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes: seconds per benchmark")
    ap.add_argument("--only", nargs="+", metavar="NAME", help="run only these benchmarks (estimate or bench_estimate)")
    ap.add_argument("--list", action="store_true", help="list the benchmarks and exit")
    ap.add_argument("--write", action="store_true", help="rewrite BENCHMARKS.md even after a --quick run")
    ap.add_argument("--no-write", action="store_true", help="do not rewrite BENCHMARKS.md")
    ap.add_argument("--page-only", action="store_true", help="rewrite BENCHMARKS.md from saved results, run nothing")
    args = ap.parse_args(argv)

    modules = discover()
    if args.list:
        print("\n".join(m.removeprefix("bench_") for m in modules))
        return 0
    chosen = modules
    if args.only:
        chosen = [_module_name(n) for n in args.only]
        unknown = [m for m in chosen if m not in modules]
        if unknown:
            print(f"unknown benchmark(s): {', '.join(unknown)}; known: "
                  f"{', '.join(m.removeprefix('bench_') for m in modules)}", file=sys.stderr)
            return 2
    if args.page_only:
        print(f"wrote {write_page(modules)}")
        return 0

    summary = []
    for module in chosen:
        print(f"== {module} {'(quick) ' if args.quick else ''}...", flush=True)
        result = run_one(module, args.quick)
        path = common.save(result)
        print(common.report(result))
        status = "FAILED: " + result["error"] if result.get("error") else "ok"
        print(f"-- {module}: {result['wall_s']:.1f} s, {status}, results {path}\n", flush=True)
        missed = sum(1 for t in result["targets"] if not t["met"])
        summary.append([module, result["wall_s"], len(result["targets"]) - missed, missed, status])
    print(common.table_text({"title": "Run summary", "columns": ["benchmark", "wall s", "targets met",
                                                                  "targets missed", "status"], "rows": summary}))
    if (not args.quick or args.write) and not args.no_write:
        print(f"\nwrote {write_page(modules)}")
    return 1 if any(r[4] != "ok" for r in summary) else 0


if __name__ == "__main__":
    sys.exit(main())
