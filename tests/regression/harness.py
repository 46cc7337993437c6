"""The regression harness: run a ptzcal command in-process, flatten its output, compare with a golden.

A case (:class:`Case`, listed in :mod:`tests.regression.cases`) is one ``ptzcal`` command line run by
click's CliRunner with the working folder set to a copy of ``tests/regression/inputs/`` (so every path
in a command line and in an output is a short relative name). What is compared:

- standard output, parsed as YAML/JSON (or, for human-readable text, split into lines and tokens),
  against ``golden/<case>.yaml`` (which also records the exit code);
- every file the case writes (``Case.produces``) against the committed file of the same name in
  ``inputs/``: YAML/JSON key by key, numeric tables cell by cell, PNGs by mean absolute pixel difference.

Numbers are compared with ``|got - golden| <= max(abs, rel * |golden|)`` using the per-case, per-key
tolerances of ``tolerances.yaml``; strings, booleans and list lengths must match exactly. A mismatch is
reported as a table of numbers (key, golden, got, |diff|, tol).
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import shutil
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
INPUTS = HERE / "inputs"
GOLDEN = HERE / "golden"
TOLERANCES = HERE / "tolerances.yaml"
DATA = ROOT.parent / "shared" / "data"
DATA_TOKEN = "{data}"


@dataclass(frozen=True)
class Case:
    """One command line of the regression suite.

    ``argv``: the arguments after ``ptzcal``; ``{data}`` stands for the ``../shared/data`` folder.
    ``produces``: files (relative names) the command writes; regenerating puts them in ``inputs/``,
    where later cases can read them. ``needs_data``: skip when ``../shared/data`` is absent.
    """

    name: str
    argv: tuple[str, ...]
    produces: tuple[str, ...] = ()
    needs_data: bool = False

    def args(self) -> list[str]:
        return [a.replace(DATA_TOKEN, str(DATA)) for a in self.argv]


@dataclass
class Outcome:
    """What one run of a case gave."""

    exit_code: int
    stdout: object          # parsed stdout (mapping, list, or {"text": [...]}) or None when empty
    stderr: str
    files: dict[str, Path]  # produced name -> path
    exception: BaseException | None = None


@dataclass
class Mismatch:
    key: str
    golden: object
    got: object
    diff: float | None = None
    tol: float | None = None

    def row(self) -> list[str]:
        def cell(v):
            if isinstance(v, float):
                return f"{v:.10g}"
            s = repr(v)
            return s if len(s) <= 40 else s[:37] + "..."
        return [self.key, cell(self.golden), cell(self.got),
                "" if self.diff is None else f"{self.diff:.3g}", "" if self.tol is None else f"{self.tol:.3g}"]


# ---------------------------------------------------------------------------------------------- running

@contextlib.contextmanager
def working_folder(path: Path):
    old = Path.cwd()
    os.chdir(path)
    try:
        yield path
    finally:
        os.chdir(old)


def _runner():
    from click.testing import CliRunner

    try:
        return CliRunner(mix_stderr=False)
    except TypeError:  # click >= 8.2 keeps stderr apart by default
        return CliRunner()


def parse_stdout(text: str):
    """Parse a command's standard output: YAML/JSON when it is a mapping or list, else text tokens."""
    if not text.strip():
        return None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        data = None
    if isinstance(data, (dict, list)):
        return data
    return {"text": [line.split() for line in text.splitlines() if line.strip()]}


def run_case(case: Case, folder: Path) -> Outcome:
    """Run ``ptzcal <case.argv>`` in ``folder`` (which must hold the inputs) through CliRunner."""
    from ptzcal.cli.main import cli

    with working_folder(folder):
        res = _runner().invoke(cli, case.args(), catch_exceptions=True)
    exc = res.exception if res.exception is not None and not isinstance(res.exception, SystemExit) else None
    try:
        stderr = res.stderr
    except ValueError:  # stderr mixed into output (old click)
        stderr = ""
    files = {name: folder / name for name in case.produces}
    return Outcome(res.exit_code, parse_stdout(res.stdout), stderr, files, exc)


def copy_inputs(dest: Path, exclude=()) -> Path:
    """Copy the committed ``inputs/`` into ``dest`` (the files are small), leaving out ``exclude``
    (a case's own products, so a command that stops writing them is caught), and return ``dest``."""
    dest.mkdir(parents=True, exist_ok=True)
    if INPUTS.is_dir():
        for p in INPUTS.rglob("*"):
            rel = p.relative_to(INPUTS).as_posix()
            if p.is_file() and rel not in exclude:
                (dest / rel).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(p, dest / rel)
    return dest


# ---------------------------------------------------------------------------------------------- flattening

def normalize(value):
    """Make an output comparable across machines: the shared data path becomes ``{data}``."""
    if isinstance(value, dict):
        return {str(k): normalize(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [normalize(v) for v in value]
    if isinstance(value, str):
        return value.replace(str(DATA), DATA_TOKEN)
    return value


def flatten(value, prefix: str = "") -> dict[str, object]:
    """Nested mappings and lists to ``{"a.b[0][1]": leaf}``; a list also records ``"a.b[#]"``: its length."""
    out: dict[str, object] = {}
    if isinstance(value, dict):
        for k, v in value.items():
            out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    elif isinstance(value, (list, tuple)):
        out[f"{prefix}[#]"] = len(value)
        for i, v in enumerate(value):
            out.update(flatten(v, f"{prefix}[{i}]"))
    else:
        out[prefix] = _number(value)
    return out


def _number(v):
    """Numeric strings inside text tokens ("1.25", "3px" stays a string) become floats."""
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            return v
    return v


def _number_or_text(cell: str):
    try:
        return float(cell)
    except ValueError:
        return cell


def file_content(path: Path):
    """A produced file as a comparable structure: mapping, numeric table, PNG pixels or text tokens."""
    suffix = path.suffix.lower()
    if suffix == ".png":
        import cv2

        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        return {"__png__": img}
    text = path.read_text(encoding="utf-8")
    if suffix == ".csv":  # a table with a header: rows of named cells, numbers compared within tolerance
        import csv
        import io

        return {"rows": [{k: _number_or_text(v) for k, v in row.items()} for row in csv.DictReader(io.StringIO(text))]}
    if suffix in (".yaml", ".yml", ".json"):
        from ptzcal.io.text import parse_mapping

        return normalize(parse_mapping(text, str(path)))
    from ptzcal.errors import InputError
    from ptzcal.io.text import parse_table

    try:
        return {"table": parse_table(text, None, str(path)).tolist()}
    except InputError:
        return parse_stdout(text)


# ---------------------------------------------------------------------------------------------- tolerances

@lru_cache(maxsize=1)
def load_tolerances() -> dict:
    with open(TOLERANCES, encoding="utf-8") as fh:
        return yaml.safe_load(fh) or {}


def _glob(pattern: str) -> re.Pattern:
    # only "*" is a wildcard, so keys with [i] need no escaping
    return re.compile("^" + re.escape(pattern).replace(r"\*", ".*") + "$")


def tolerance_for(case: str, key: str, tolerances: dict | None = None) -> dict:
    """The tolerance of ``key`` in ``case``: the last matching pattern of the case, else the case default,
    else the global default. A tolerance is ``{abs: a, rel: r}`` or ``{ignore: true}``."""
    tol = tolerances if tolerances is not None else load_tolerances()
    chosen = dict(tol.get("default", {"abs": 1e-9, "rel": 1e-9}))
    for pat in tol.get("ignore", []):
        if _glob(pat).match(key):
            return {"ignore": True}
    spec = (tol.get("cases") or {}).get(case) or {}
    chosen.update(spec.get("default", {}))
    for pat, t in (spec.get("keys") or {}).items():
        if _glob(pat).match(key):
            chosen = dict(chosen, **t)
    return chosen


# ---------------------------------------------------------------------------------------------- comparing

def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def compare(case: str, golden, got, prefix: str = "", tolerances: dict | None = None) -> list[Mismatch]:
    """Every difference between ``golden`` and ``got`` beyond its tolerance, as a list of Mismatch.

    Keys present in ``golden`` and missing in ``got`` are mismatches; keys only in ``got`` (a command
    that learned a new output key) are not: regenerate the goldens to start tracking them.
    """
    if isinstance(golden, dict) and "__png__" in golden:
        return _compare_png(case, prefix, golden["__png__"], (got or {}).get("__png__"), tolerances)
    g, n = flatten(golden, prefix), flatten(got, prefix)
    bad: list[Mismatch] = []
    for key, gv in g.items():
        t = tolerance_for(case, key, tolerances)
        if t.get("ignore"):
            continue
        if key not in n:
            bad.append(Mismatch(key, gv, "<missing>"))
            continue
        nv = n[key]
        if _is_num(gv) and _is_num(nv) and not key.endswith("[#]"):
            gf, nf = float(gv), float(nv)
            if math.isnan(gf) and math.isnan(nf):
                continue
            diff = abs(nf - gf)
            allowed = max(float(t.get("abs", 0.0)), float(t.get("rel", 0.0)) * abs(gf))
            if not diff <= allowed:
                bad.append(Mismatch(key, gf, nf, diff, allowed))
        elif gv != nv:
            bad.append(Mismatch(key, gv, nv))
    return bad


def _compare_png(case, key, golden, got, tolerances) -> list[Mismatch]:
    t = tolerance_for(case, key + ".mean_abs_diff", tolerances)
    if got is None or golden is None or got.shape != golden.shape:
        return [Mismatch(key + ".shape", getattr(golden, "shape", None), getattr(got, "shape", None))]
    diff = float(np.mean(np.abs(got.astype(np.float64) - golden.astype(np.float64))))
    allowed = float(t.get("abs", 0.0))
    return [] if diff <= allowed else [Mismatch(key + ".mean_abs_diff", 0.0, diff, diff, allowed)]


def diff_table(case: str, mismatches: list[Mismatch], limit: int = 40) -> str:
    """A readable table of the mismatches (the first ``limit``)."""
    head = ["key", "golden", "got", "|diff|", "tol"]
    rows = [head] + [m.row() for m in mismatches[:limit]]
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
    lines = [f"regression case {case!r}: {len(mismatches)} value(s) outside tolerance "
             f"(regenerate with `python -m tests.regression.regenerate --only {case}` if the change is intended)"]
    for j, r in enumerate(rows):
        lines.append("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))
        if j == 0:
            lines.append("  ".join("-" * w for w in widths))
    if len(mismatches) > limit:
        lines.append(f"... and {len(mismatches) - limit} more")
    return "\n".join(lines)


def golden_record(outcome: Outcome) -> dict:
    """What ``golden/<case>.yaml`` stores: the exit code, the parsed stdout, and for failures stderr."""
    rec = {"exit_code": outcome.exit_code, "stdout": normalize(outcome.stdout)}
    if outcome.exit_code != 0:
        rec["stderr"] = normalize(outcome.stderr.strip())
    return rec


def check_case(case: Case, outcome: Outcome) -> list[Mismatch]:
    """Compare an outcome with the committed golden and the committed produced files."""
    if outcome.exception is not None:
        raise outcome.exception
    bad: list[Mismatch] = []
    golden_file = GOLDEN / f"{case.name}.yaml"
    with open(golden_file, encoding="utf-8") as fh:
        golden = yaml.safe_load(fh)
    bad += compare(case.name, golden, golden_record(outcome))
    for name, path in outcome.files.items():
        if not path.exists():
            bad.append(Mismatch(name, "<file>", "<not written>"))
            continue
        bad += compare(case.name, file_content(INPUTS / name), file_content(path), prefix=name)
    return bad
