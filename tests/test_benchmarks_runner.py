"""The benchmark runner (benchmarks/__main__.py): discovery and the BENCHMARKS.md page; and quick runs of a few
benchmarks (their accuracy targets, never their timings). Tests elsewhere take their fixtures from ptzcal.synth,
not from benchmarks/."""

from __future__ import annotations

import numpy as np

from benchmarks import __main__ as runner


def test_discover_finds_only_bench_modules():
    mods = runner.discover()
    assert all(m.startswith("bench_") for m in mods)
    assert "common" not in mods and "plots" not in mods


def test_page_shows_tables_targets_misses_and_failures():
    results = [
        {"name": "alpha", "module": "bench_alpha", "wall_s": 1.5, "time": "2026-01-01 00:00:00",
         "tables": [{"title": "Speed", "columns": ["n", "ratio"], "rows": [[100, 7.25]]}],
         "targets": [{"what": "ratio at 1e6", "target": ">= 6", "measured": 7.25, "met": True},
                     {"what": "rmse/crlb", "target": "<= 1.18", "measured": 1.4, "met": False}],
         "plots": []},
        {"name": "beta", "module": "bench_beta", "wall_s": 0.1, "error": "RuntimeError: boom", "tables": [],
         "targets": [], "plots": []},
    ]
    page = runner.render_page(results)
    assert "| n | ratio |" in page and "7.25" in page
    assert "1 of 3 targets met." in page
    assert "| alpha | rmse/crlb | <= 1.18 | 1.4 | NO |" in page
    assert "RuntimeError: boom" in page
    assert runner.COMMAND in page and "## Machine" in page


def test_page_keeps_benchmarks_not_rerun_here():
    """A run of one benchmark keeps the other benchmarks' sections and target rows from the page as it was."""
    old = {"name": "alpha", "module": "bench_alpha", "wall_s": 2.0, "time": "2026-01-01 00:00:00",
           "tables": [{"title": "Alpha table", "columns": ["x"], "rows": [[1]]}],
           "targets": [{"what": "max |diff| px", "target": "<= 1e-6", "measured": "1e-9", "met": True}], "plots": []}
    new = {"name": "beta", "module": "bench_beta", "wall_s": 1.0, "time": "2026-01-02 00:00:00", "tables": [],
           "targets": [{"what": "speed", "target": ">= 2x", "measured": "1.5x", "met": False}], "plots": []}
    previous = runner.render_page([old])
    page = runner.render_page([new], previous, ["bench_alpha", "bench_beta"])
    assert "## alpha" in page and "Alpha table" in page and "kept from the previous page" in page
    assert "| alpha | max |diff| px | <= 1e-6 | 1e-9 | yes |" in page
    assert "| beta | speed | >= 2x | 1.5x | NO |" in page and "1 of 2 targets met." in page
    again = runner.render_page([new], page, ["bench_alpha", "bench_beta"])  # a second partial run
    assert again.count(runner.KEPT_NOTE) == 1 and again.count("Alpha table") == 1


def test_crlb_sweep_quick_smoke():
    """The accuracy sweep runs (quick: 12 trials, ~4 s): pinv breaks at a34 = 0, the refined estimate does not."""
    from benchmarks import bench_crlb_sweep

    res = bench_crlb_sweep.run(quick=True)
    assert res["name"] == "crlb_sweep" and len(res["tables"]) == 4
    a34 = next(t for t in res["targets"] if t["what"].startswith("a34 = 0"))
    assert a34["met"], a34


def test_importing_a_benchmark_makes_no_folder():
    """bench_pan made its bytecode folder at import (bench_rotation_sweep imports it, and so does the runner's
    discovery): a temporary folder left behind by every import. It is made by run() now, and removed after it."""
    import subprocess
    import sys

    code = ("import tempfile\nmade = []\nfor name in ('mkdtemp', 'TemporaryDirectory'):\n"
            "    real = getattr(tempfile, name)\n"
            "    setattr(tempfile, name, lambda *a, _real=real, **k: made.append(1) or _real(*a, **k))\n"
            "import benchmarks.bench_pan, benchmarks.bench_rotation_sweep\nprint(len(made))\n"
            "try:\n    benchmarks.bench_pan._env()\nexcept RuntimeError:\n    print('refused')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["0", "refused"], out.stdout


def test_decompose_quick_smoke():
    """benchmarks/bench_decompose.py runs (quick); checks its accuracy and proper-rotation targets, never timings."""
    from benchmarks.bench_decompose import run

    result = run(quick=True)
    assert result["name"] == "decompose" and len(result["tables"]) == 4  # speed, rotvec, exact, noisy
    accuracy, rotations_ok, rotvec_ok = result["targets"][2], result["targets"][3], result["targets"][5]
    assert accuracy["met"] and rotations_ok["met"] and rotvec_ok["met"]


def test_estimate_quick_smoke():
    """benchmarks/bench_estimate.py runs (quick: a few s); checks the same-RMS target, never timings."""
    from benchmarks.bench_estimate import run

    result = run(quick=True)
    assert result["name"] == "estimate" and len(result["tables"]) == 2
    same_rms = result["targets"][1]
    assert same_rms["met"], same_rms
    accuracy = np.array([row[1:] for row in result["tables"][1]["rows"]], dtype=float)
    assert accuracy.shape == (5, 8) and np.isfinite(accuracy).all() and (accuracy > 0).all()


def test_aim_quick_smoke():
    # runs benchmarks/bench_aim.py at its quick size (~2 s); checks its accuracy targets, never its timings
    from benchmarks.bench_aim import run

    result = run(quick=True)
    assert [t["title"].split(":")[0] for t in result["tables"]][:1] == ["Speed"]
    accuracy = [t for t in result["targets"] if "faster" not in t["target"] and not t["target"].startswith(">=")]
    assert len(accuracy) == 5 and all(t["met"] for t in accuracy), accuracy


def test_no_other_test_imports_the_benchmarks():
    """Tests take their fixtures from ptzcal.synth (or tests' own helpers): only this file imports benchmarks/."""
    import ast
    from pathlib import Path

    here = Path(__file__).resolve()
    importers = []
    for path in sorted(here.parent.rglob("*.py")):
        if path == here:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            if any(n == "benchmarks" or n.startswith("benchmarks.") for n in names):
                importers.append(f"{path.relative_to(here.parent)}:{node.lineno}")
    assert importers == [], importers
