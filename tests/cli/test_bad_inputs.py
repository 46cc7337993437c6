"""Every bad input of :mod:`tests.cli.bad_inputs`, through click's CliRunner and as a subprocess.

For each case: the exit code; stderr is one ``ptzcal: error:`` line (exit 1), click's usage message
(exit 2) or only ``ptzcal: warning:`` lines (exit 0), never a traceback or an "internal error"; the
folder holds exactly the inputs plus the case's outputs afterwards (no output file, no temporary file
left by a failed run); the inputs are unchanged (except a model edited in place). The subprocess runs
go concurrently (a module fixture) and are checked one test per case. Also: SIGTERM to a running
command leaves no file behind, and docs/errors.md holds the generated table.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import hashlib
import importlib
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from tests.cli.bad_inputs import CASES, Case, markdown

ROOT = Path(__file__).resolve().parents[2]
IDS = [c.name for c in CASES]
assert len(set(IDS)) == len(IDS), "case names must be unique"
TIMEOUT_S = 300  # a guard against a hang, not a speed test: a loaded 2-core machine took 60 s for one case


#: the subprocess run of every SAMPLE_EVERY-th case is in the default run; all of them with ``pytest -m slow``
SAMPLE_EVERY = 8


def _params(sampled: bool = False):
    """One param per case; with ``sampled``, all but every SAMPLE_EVERY-th case (and the cases of streams and
    files that only a real process shows: issue 12) are marked slow."""
    out = []
    for k, c in enumerate(CASES):
        marks = [pytest.mark.xfail(strict=True, reason=c.xfail)] if c.xfail else []
        if sampled and k % SAMPLE_EVERY and c.issue != 12:
            marks.append(pytest.mark.slow)
        out.append(pytest.param(c, id=c.name, marks=marks))
    return out


def snapshot(folder: Path) -> dict[str, str]:
    """Every file and folder under ``folder`` (hidden ones too): path -> content hash ('dir' for a folder)."""
    out = {}
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder).as_posix()
        out[rel] = "dir" if p.is_dir() else "fifo" if p.is_fifo() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def check(case: Case, code: int, stderr: str, folder: Path, before: dict[str, str]) -> None:
    """The contract for one run of ``case`` (see the module docstring)."""
    assert "Traceback" not in stderr and "internal error" not in stderr, stderr
    assert code == case.exit_code, f"exit {code}, expected {case.exit_code}; stderr:\n{stderr}"
    lines = stderr.splitlines()
    if code == 1:
        assert len(lines) == 1, f"expected one stderr line, got {len(lines)}:\n{stderr}"
        assert lines[0].startswith("ptzcal: error: "), lines[0]
        assert re.search(case.stderr, lines[0]), f"{case.stderr!r} not in {lines[0]!r}"
    elif code == 2:
        assert lines and lines[0].startswith("Usage: ptzcal "), stderr
        errors = [ln for ln in lines if ln.startswith("Error: ")]
        assert len(errors) == 1 and re.search(case.stderr, errors[0]), stderr
    else:
        assert all(ln.startswith("ptzcal: warning: ") for ln in lines), stderr
        if case.stderr == "^$":
            assert not lines, stderr
        else:
            assert any(re.search(case.stderr, ln) for ln in lines), f"{case.stderr!r} not in\n{stderr}"

    after = snapshot(folder)
    for path, digest in before.items():
        assert path in after, f"input {path} was deleted"
        if path in case.rewrites and code == 0:
            assert after[path] != digest, f"{path} should have been rewritten in place"
        else:
            assert after[path] == digest, f"input {path} was changed"
    new = sorted(set(after) - set(before))
    assert new == sorted(case.outputs), f"files left: {new}, expected {sorted(case.outputs)}"
    if case.warnings_key:
        result = yaml.safe_load((folder / case.outputs[0]).read_text())
        warnings = result.get("warnings") if isinstance(result, dict) else None
        assert warnings and any(re.search(case.stderr, w) for w in warnings), warnings


def _prepare(case: Case, folder: Path) -> dict[str, str]:
    folder.mkdir(parents=True)
    case.make(folder)
    return snapshot(folder)


@contextlib.contextmanager
def _time_limit(seconds: float):
    """Raise TimeoutError in the main thread after ``seconds`` (a case that hangs fails instead of stalling)."""
    def fire(signum, frame):
        raise TimeoutError(f"the command ran for more than {seconds} s")
    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@pytest.mark.parametrize("case", _params())
def test_cli_runner(case: Case, runner, cli, tmp_path, monkeypatch):
    folder = tmp_path / "work"
    before = _prepare(case, folder)
    monkeypatch.chdir(folder)
    for name, value in case.env.items():
        monkeypatch.setenv(name, value)
    for target, value in case.patch.items():
        module, attr = target.split(":")
        monkeypatch.setattr(importlib.import_module(module), attr, value)
    with _time_limit(TIMEOUT_S):
        res = runner.invoke(cli, list(case.argv), input=case.stdin, prog_name="ptzcal")
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        raise AssertionError(f"exception escaped the CLI: {res.exception!r}") from res.exception
    check(case, res.exit_code, res.stderr, folder, before)


def _subprocess_argv(case: Case) -> list[str]:
    if not case.patch:
        return [sys.executable, "-m", "ptzcal", *case.argv]
    # set the patched attributes in the child, then run the CLI's own entry point
    lines = ["import importlib, sys"]
    for target, value in case.patch.items():
        module, attr = target.split(":")
        lines.append(f"setattr(importlib.import_module({module!r}), {attr!r}, {value!r})")
    lines += ["from ptzcal.cli.main import main", "sys.exit(main(sys.argv[1:]))"]
    return [sys.executable, "-c", "\n".join(lines), *case.argv]


def _env(extra: dict | None = None) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    env.pop("PTZCAL_MAX_IMAGE_PIXELS", None)
    env.update(extra or {})
    return env


def _run_subprocess(case: Case, folder: Path):
    try:
        r = subprocess.run(_subprocess_argv(case), cwd=folder, env=_env(case.env), input=case.stdin or b"",
                           capture_output=True, timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return None, f"timed out after {TIMEOUT_S} s"
    return r.returncode, r.stderr.decode("utf-8", "replace")


@pytest.fixture(scope="module")
def subprocess_runs(tmp_path_factory, request):
    """Every selected case (the default run: a sample; ``-m slow``: the rest) run as ``python -m ptzcal ...``
    in its own folder, a few at a time: name -> (folder, snapshot before, exit code, stderr)."""
    selected = {item.callspec.params["case"].name for item in request.session.items
                if getattr(item, "originalname", None) == "test_subprocess" and hasattr(item, "callspec")}
    base = tmp_path_factory.mktemp("bad_inputs_subprocess")
    prepared = {c.name: (base / f"case{k:03d}", c) for k, c in enumerate(CASES) if c.name in selected}
    before = {name: _prepare(c, folder) for name, (folder, c) in prepared.items()}
    workers = max(4, (os.cpu_count() or 2) + 2)  # the children are mostly start-up (imports): overlap them
    with concurrent.futures.ThreadPoolExecutor(workers) as pool:
        futures = {name: pool.submit(_run_subprocess, c, folder) for name, (folder, c) in prepared.items()}
        return {name: (prepared[name][0], before[name], *f.result()) for name, f in futures.items()}


@pytest.mark.parametrize("case", _params(sampled=True))
def test_subprocess(case: Case, subprocess_runs):
    folder, before, code, stderr = subprocess_runs[case.name]
    assert code is not None, stderr
    check(case, code, stderr, folder, before)


# --------------------------------------------------------------------------------------------------


def test_sigterm_while_outputs_are_staged(tmp_path):
    """SIGTERM while ``calibrate --draw`` has staged PNGs: exit 143, the one 'terminated' line, no file left (not
    even a temporary one), no input changed.

    The last image is a FIFO: the command stages the drawings of the twelve images before it and then waits to
    open it, so the test sends the signal when all twelve are staged (a readiness marker, not a sleep) and the
    command cannot have finished, whatever the load (with twelve real images it could end first)."""
    import cv2
    import numpy as np

    rng = np.random.default_rng(0)
    names = []
    for k in range(12):  # noise images: the board is never found, so each gets a drawing at once
        img = cv2.GaussianBlur(rng.uniform(0, 255, (600, 800)).astype(np.uint8), (0, 0), 1.5)
        names.append(f"n{k:02d}.png")
        cv2.imwrite(str(tmp_path / names[-1]), img)
    os.mkfifo(tmp_path / "n12.png")  # opened for reading only when a writer comes: never, in this test
    (tmp_path / "drawn").mkdir()
    before = snapshot(tmp_path)
    proc = subprocess.Popen([sys.executable, "-m", "ptzcal", "calibrate", *names, "n12.png", "--chessboard", "9x6",
                             "--draw", "drawn", "-o", "out.yaml"], cwd=tmp_path, env=_env(), stderr=subprocess.PIPE,
                            stdout=subprocess.PIPE)
    try:
        deadline = time.monotonic() + TIMEOUT_S
        while len(list((tmp_path / "drawn").iterdir())) < len(names):  # the twelve drawings are staged
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "the drawings were not staged"
            time.sleep(0.05)
        staged = [p.name for p in (tmp_path / "drawn").iterdir()]
        assert all(n.startswith(".") for n in staged), staged  # staged, not yet renamed onto their names
        assert proc.poll() is None  # waiting for the FIFO: the signal comes while the command runs
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = err.decode()
    assert proc.returncode == 128 + signal.SIGTERM, (proc.returncode, err)
    assert err.splitlines() == ["ptzcal: terminated (SIGTERM); no output file written"], err
    assert snapshot(tmp_path) == before


def test_sigterm_says_so(tmp_path):
    """SIGTERM while ``estimate`` waits for its input (a FIFO, so that the moment is known): exit 143, the
    one 'terminated' line, no output file."""
    fifo = tmp_path / "rig.txt"
    os.mkfifo(fifo)
    proc = subprocess.Popen([sys.executable, "-m", "ptzcal", "estimate", "rig.txt", "-o", "out.yaml"], cwd=tmp_path,
                            env=_env(), stderr=subprocess.PIPE, stdout=subprocess.PIPE)
    writer = None
    try:
        deadline = time.monotonic() + TIMEOUT_S
        while writer is None:  # opening the FIFO for writing succeeds once ptzcal has opened it to read
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "ptzcal never opened its input"
            try:
                writer = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
            except OSError:
                time.sleep(0.02)
        proc.send_signal(signal.SIGTERM)  # ptzcal is blocked reading: no data has been written
        _, err = proc.communicate(timeout=TIMEOUT_S)
    finally:
        if writer is not None:
            os.close(writer)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = err.decode()
    assert proc.returncode == 128 + signal.SIGTERM, (proc.returncode, err)
    assert err.splitlines() == ["ptzcal: terminated (SIGTERM); no output file written"], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rig.txt"]


def test_errors_page_holds_the_generated_table():
    text = (ROOT / "docs" / "errors.md").read_text(encoding="utf-8")
    m = re.search(r"<!-- bad-inputs:start -->\n(.*?)<!-- bad-inputs:end -->", text, re.S)
    assert m, "docs/errors.md lacks the <!-- bad-inputs:start --> ... <!-- bad-inputs:end --> markers"
    assert m.group(1) == markdown(), ("docs/errors.md table is stale: paste `python -m tests.cli.bad_inputs` "
                                      "between the markers")


def test_table_covers_every_command():
    from tests.cli.test_cli_conventions import COMMANDS

    covered = {" ".join(c.argv[:2]) if c.argv[0] in ("model", "synth", "fleet") else c.argv[0] for c in CASES}
    names = {name for name, _ in COMMANDS} | {"pan", "synth pair"}
    assert names <= covered, sorted(names - covered)
    assert {c.issue for c in CASES} >= {2, 3, 4, 5, 6, 7}
    assert all(c.gets and c.stderr for c in CASES)
