"""Issue 12: what the bad-input table cannot express (real streams, concurrent processes, signals, users).

Each test runs ``python -m ptzcal`` as a subprocess, the way a shell does, and checks the contract:
exit 0 with the right answer, or exit 1 with the one ``ptzcal: error:`` line, and no file lost.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from tests.cli import bad_inputs as bi
from tests.cli.test_bad_inputs import _env, snapshot

PTZCAL = [sys.executable, "-m", "ptzcal"]
TIMEOUT_S = 300


def run(argv, cwd, **kw):
    return subprocess.run([*PTZCAL, *argv], cwd=cwd, env=_env(), capture_output=True, timeout=TIMEOUT_S, **kw)


def shell(script: str, cwd) -> subprocess.CompletedProcess:
    """``script`` run by sh, with ``$PTZCAL`` the command (for redirections such as ``>&-``)."""
    env = _env({"PTZCAL": " ".join(PTZCAL)})
    return subprocess.run(["sh", "-c", script], cwd=cwd, env=env, capture_output=True, timeout=TIMEOUT_S)


def one_error(r, pattern: str) -> None:
    err = r.stderr.decode()
    assert r.returncode == 1, (r.returncode, err)
    assert len(err.splitlines()) == 1 and err.startswith("ptzcal: error: "), err
    assert re.search(pattern, err), (pattern, err)


@pytest.fixture
def rig(tmp_path):
    bi.RIG(tmp_path)
    return tmp_path


# ----- silently wrong


@pytest.mark.parametrize("orientation", [2, 6])
def test_exif_flag_does_not_change_the_pan(tmp_path, runner, cli, monkeypatch, orientation):
    """Flag 2 (mirror) turned pan +3 into -3; flag 6 (rotate 90) swapped pan and tilt. Now the raw pixels."""
    bi.exif_jpeg("a.jpg", bi.texture, 1)(tmp_path)
    bi.exif_jpeg("b.jpg", bi._view2(3.0), orientation)(tmp_path)
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(cli, ["pan", "a.jpg", "b.jpg", "--focal", "300", "-o", "out.yaml"])
    assert res.exit_code == 0, res.output + res.stderr
    out = yaml.safe_load((tmp_path / "out.yaml").read_text())
    assert abs(out["pan_deg"] - 3.0) < 0.05 and abs(out["tilt_deg"]) < 0.05, out
    assert re.search(rf"b\.jpg: EXIF orientation {orientation} ", res.stderr), res.stderr


# ----- data loss


def test_stdin_that_is_the_output_file_is_not_overwritten(rig):
    before = snapshot(rig)
    with open(rig / "rig.txt", "rb") as stdin:
        r = run(["estimate", "-", "-o", "rig.txt"], rig, stdin=stdin)
    one_error(r, r"refusing to overwrite rig\.txt: it is an input")
    assert snapshot(rig) == before


def test_concurrent_in_place_edits_lose_nothing(tmp_path):
    """Four ``model add-zoom`` at once on one model file: each either lands or is refused with the reason;
    the file holds exactly the steps of the runs that exited 0 (before: all exited 0, three steps lost)."""
    bi.MODEL(tmp_path)
    bi.CAM(tmp_path)
    zooms = ["0.2", "0.4", "0.6", "0.8"]
    procs = [subprocess.Popen([*PTZCAL, "model", "add-zoom", "model.yaml", "cam.yaml", "--zoom", z], cwd=tmp_path,
                              env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE) for z in zooms]
    results = [(z, p.wait(TIMEOUT_S), p.stderr.read().decode()) for z, p in zip(zooms, procs, strict=True)]
    for p in procs:
        p.stdout.close()
        p.stderr.close()
    landed = {float(z) for z, code, _ in results if code == 0}
    for z, code, err in results:
        assert code in (0, 1), (z, code, err)
        if code == 1:
            assert re.fullmatch(r"ptzcal: error: model\.yaml was changed by another program while this command "
                                r"ran; nothing written \(run the command again.*\)\n", err), err
    steps = {float(s["zoom"]) for s in yaml.safe_load((tmp_path / "model.yaml").read_text())["ptz"]["zoom"]}
    assert landed and steps == {0.0, 1.0} | landed, (results, steps)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cam.yaml", "model.yaml"]  # no temporary file left


# ----- contract breaks: the one error line, exit 1


@pytest.mark.parametrize(("script", "pattern"), [
    ("$PTZCAL estimate rig.txt >&-", r"cannot write to standard output: it is closed"),
    ("$PTZCAL estimate - -o out.yaml <&-", r"<stdin>: cannot read: it is closed"),
    ("$PTZCAL estimate rig.txt > /dev/full", r"cannot write to standard output: No space left on device"),
    ("ulimit -f 1; exec $PTZCAL synth rig --points 2000 -o big.txt",
     r"cannot write big\.txt: File too large \(the file size limit, ulimit -f\?\)"),
    ("$PTZCAL estimate - -o out.yaml < /dev/zero", r"<stdin>: not a text file \(holds a NUL byte\)"),
], ids=["stdout closed", "stdin closed", "stdout on a full disk", "ulimit -f", "stdin from /dev/zero"])
def test_streams_and_limits_give_one_error_line(rig, script, pattern):
    before = snapshot(rig)
    r = shell(script, rig)
    one_error(r, pattern)
    assert snapshot(rig) == before  # nothing left behind, not even a temporary file


def test_closed_stdout_is_fine_when_the_output_is_a_file(rig):
    r = shell("$PTZCAL estimate rig.txt -o out.yaml >&-", rig)
    assert r.returncode == 0 and r.stderr == b"", r.stderr
    assert "camera_matrix" in yaml.safe_load((rig / "out.yaml").read_text())


def test_unreadable_input_is_exit_1_like_a_missing_file(rig, runner, cli, monkeypatch):
    """click's own check made it a usage error (exit 2); ptzcal's reader names the file and the reason. Root
    reads any file: then the denial is simulated where click (os.access) and ptzcal (open) would meet it."""
    (rig / "rig.txt").chmod(0o000)
    monkeypatch.chdir(rig)
    if os.geteuid() == 0:
        import builtins

        from ptzcal.io import text

        def denied_open(path, *a, **k):
            if os.path.basename(os.fspath(path)) == "rig.txt":
                raise PermissionError(13, "Permission denied", os.fspath(path))
            return builtins.open(path, *a, **k)

        real_access = os.access
        monkeypatch.setattr(os, "access", lambda p, mode, **k: False if os.path.basename(os.fspath(p)) == "rig.txt"
                            else real_access(p, mode, **k))
        monkeypatch.setattr(text, "open", denied_open, raising=False)
    res = runner.invoke(cli, ["estimate", "rig.txt"])
    assert res.exit_code == 1, (res.exit_code, res.stderr)
    assert res.stderr == "ptzcal: error: rig.txt: cannot read: Permission denied\n", res.stderr


# ----- signals (default run: they are the cases that catch a regression of the handlers)


def _only_python_start_up(err: str) -> bool:
    """A traceback all of whose frames are Python's own start-up (site, runpy finding the module: ``<frozen
    ...>``), i.e. the signal landed before ptzcal's first line could install its handlers. Under load the
    window is wide enough to be hit (a SIGINT in runpy's find_spec, seen at load average 15)."""
    frames = re.findall(r'^\s*File "([^"]+)"', err, re.M)
    return bool(frames) and all(f.startswith("<frozen ") for f in frames)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_at_any_moment_tells_the_truth(rig, signum):
    """The signal sent from 0 to 0.6 s after the start: the process ends by the signal (before Python ran
    ptzcal's first line; nothing written), or with 128 + signal and one true line; never a traceback, never a
    message that no file was written next to a written file."""
    delays = np.linspace(0.0, 0.6, 7)
    for delay in delays:
        out = rig / "out.yaml"
        p = subprocess.Popen([*PTZCAL, "estimate", "rig.txt", "-o", "out.yaml"], cwd=rig, env=_env(),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        time.sleep(delay)
        p.send_signal(signum)
        _, err = p.communicate(timeout=TIMEOUT_S)
        err = err.decode()
        written = out.exists()
        assert "Traceback" not in err or "init_import_site" in err or _only_python_start_up(err), err
        if p.returncode == 0:  # finished before the signal
            assert written and err == "", err
        elif p.returncode == 128 + signum:
            assert len(err.splitlines()) == 1, err
            assert ("no output file written" in err) == (not written), (err, written)
        else:
            assert p.returncode in (-signum, 1) and not written, (p.returncode, err)
        if written:
            out.unlink()


def test_sigterm_during_pan_of_large_images_stops_within_a_second(tmp_path):
    """The OpenCV calls run in worker threads; the main thread exits without waiting for them (it took
    23 to 25 s before)."""
    import cv2

    from ptzcal.synth.pair import render_pair

    rng = np.random.default_rng(4)
    # 3200x2400: the SIFT run takes about 5 s on an idle machine (2400x1800 finished in 3 s, before the signal)
    big = cv2.GaussianBlur(rng.uniform(0, 255, (2400, 3200)).astype(np.float32), (0, 0), 2.0)
    big = cv2.normalize(big, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    cv2.imwrite(str(tmp_path / "a.png"), big)
    cv2.imwrite(str(tmp_path / "b.png"), render_pair(big, np.radians(2.0), 0.0, 3200.0)[0])
    # --features sift: the full-resolution detection in the thread pool (the coarse-to-fine default is done in 2.5 s)
    p = subprocess.Popen([*PTZCAL, "pan", "a.png", "b.png", "--focal", "3200", "--features", "sift", "-o", "out.yaml"],
                         cwd=tmp_path, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    time.sleep(2.5)  # start-up and reading done: detecting features
    assert p.poll() is None, p.stderr.read().decode()
    t0 = time.monotonic()
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=TIMEOUT_S)
    latency = time.monotonic() - t0
    assert p.returncode == 143, err
    assert err.decode().splitlines() == ["ptzcal: terminated (SIGTERM); no output file written"]
    assert latency < 1.0, latency
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.png", "b.png"]


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_python_cannot_propagate_still_stops_with_one_line(tmp_path, signum):
    """A signal handled inside a weakref callback or ``__del__`` (as inside the import system's module locks):
    Python would print "Exception ignored in ..." with a traceback and run on; the command stops at once
    instead, with the one true line and 128 + signal."""
    from ptzcal.cli.signals import _NAMES

    script = (
        "import os, sys\n"
        "from ptzcal.cli import signals\n"
        "from ptzcal.io.atomic import output_session\n"
        "signals.install()\n"
        "class Late:\n"
        "    def __del__(self):\n"
        f"        raise signals.Interrupted({int(signum)})\n"
        "with output_session():\n"
        "    signals.set_phase('running')\n"
        "    x = Late()\n"
        "    del x\n"
        "    print('ran on', flush=True)\n"
    )
    p = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=_env(), capture_output=True,
                       timeout=TIMEOUT_S)
    err = p.stderr.decode()
    assert p.returncode == 128 + signum, (p.returncode, err)
    assert err.splitlines() == [f"ptzcal: {_NAMES[signum]}; no output file written"], err
    assert b"ran on" not in p.stdout
