"""Regenerate the regression inputs and goldens: ``python -m tests.regression.regenerate [--only NAME ...]``.

Runs every case of :mod:`tests.regression.cases` in order inside ``tests/regression/inputs/`` (so its
products become the committed inputs of later cases) and writes ``golden/<case>.yaml``. Run it from the
project root after an intended change of results, then review ``git diff tests/regression`` before
committing: the diff is the change of behaviour.
"""

from __future__ import annotations

import argparse
import sys

import yaml

from .cases import CASES
from .harness import DATA, GOLDEN, INPUTS, golden_record, run_case


def regenerate(only: list[str] | None = None) -> int:
    INPUTS.mkdir(parents=True, exist_ok=True)
    GOLDEN.mkdir(parents=True, exist_ok=True)
    names = {c.name for c in CASES}
    unknown = set(only or []) - names
    if unknown:
        print(f"unknown case(s): {', '.join(sorted(unknown))}; known: {', '.join(sorted(names))}", file=sys.stderr)
        return 2
    failed = 0
    for case in CASES:
        if only and case.name not in only:
            continue
        if case.needs_data and not DATA.is_dir():
            print(f"skip {case.name}: {DATA} not available")
            continue
        out = run_case(case, INPUTS)
        if out.exception is not None:
            print(f"FAIL {case.name}: {type(out.exception).__name__}: {out.exception}", file=sys.stderr)
            failed += 1
            continue
        missing = [n for n, p in out.files.items() if not p.exists()]
        if missing:
            print(f"FAIL {case.name}: did not write {', '.join(missing)}", file=sys.stderr)
            failed += 1
            continue
        with open(GOLDEN / f"{case.name}.yaml", "w", encoding="utf-8") as fh:
            fh.write(f"# golden output of: ptzcal {' '.join(case.argv)}\n"
                     "# regenerate with: python -m tests.regression.regenerate --only " + case.name + "\n")
            yaml.safe_dump(golden_record(out), fh, sort_keys=False, default_flow_style=None, width=120)
        print(f"ok   {case.name} (exit {out.exit_code}, {len(out.files)} file(s))")
    return 1 if failed else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.regression.regenerate", description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", metavar="NAME", help="regenerate only these cases")
    args = ap.parse_args(argv)
    return regenerate(args.only)


if __name__ == "__main__":
    sys.exit(main())
