"""The CLI's output contract: outputs appear only on success, inputs are never overwritten, a missing
output folder is refused before any work, SIGTERM leaves nothing behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "samples" / "rig.txt"


def test_missing_output_folder_is_refused_before_reading_the_input(runner, cli, tmp_path):
    # the input does not exist either: the output folder is checked first, while the options are parsed
    res = runner.invoke(cli, ["estimate", str(tmp_path / "absent.txt"), "-o", str(tmp_path / "nope" / "e.yaml")])
    assert res.exit_code == 1
    assert "folder" in res.stderr and "nope does not exist" in res.stderr
    assert "absent.txt" not in res.stderr


def test_output_naming_the_input_is_refused(runner, cli, tmp_path):
    rig = tmp_path / "rig.txt"
    rig.write_bytes(RIG.read_bytes())
    res = runner.invoke(cli, ["estimate", str(rig), "-o", str(rig)])
    assert res.exit_code == 1
    assert res.stderr.strip() == f"ptzcal: error: refusing to overwrite {rig}: it is an input of this command " \
                                 "(write the output to another file)"
    assert rig.read_bytes() == RIG.read_bytes()
    assert sorted(os.listdir(tmp_path)) == ["rig.txt"]


def test_model_commands_edit_their_model_in_place_but_not_other_inputs(runner, cli, tmp_path):
    model = tmp_path / "m.yaml"
    assert runner.invoke(cli, ["model", "init", "--fx", "1000", "--image-size", "1280x960",
                               "-o", str(model)]).exit_code == 0
    step = tmp_path / "step.yaml"
    step.write_text("intrinsics: {fx: 1200, fy: 1200, ox: 640, oy: 480, skew: 0}\n")
    res = runner.invoke(cli, ["model", "add-zoom", str(model), str(step), "--zoom", "2"])
    assert res.exit_code == 0, res.stderr
    zooms = [s["zoom"] for s in yaml.safe_load(model.read_text())["ptz"]["zoom"]]
    assert 2.0 in zooms
    before = step.read_text()
    res = runner.invoke(cli, ["model", "add-zoom", str(model), str(step), "--zoom", "3", "-o", str(step)])
    assert res.exit_code == 1 and "refusing to overwrite" in res.stderr
    assert step.read_text() == before


def test_center_out_of_range_keeps_its_table_and_exits_1(runner, cli, tmp_path):
    pixels = tmp_path / "px.txt"
    pixels.write_text("640 480\n1270 10\n")
    out = tmp_path / "aim.csv"
    intr = tmp_path / "cam.yaml"
    intr.write_text("intrinsics: {fx: 800, fy: 800, ox: 640, oy: 480, skew: 0}\n")
    res = runner.invoke(cli, ["center", "--pixels", str(pixels), "--intrinsics", str(intr), "--tilt", "20",
                              "--tilt-range", "-30", "30", "--format", "csv", "-o", str(out)])
    assert res.exit_code == 1 and "outside the head's range" in res.stderr
    rows = out.read_text().splitlines()
    assert len(rows) == 3 and "reachable" in rows[0]


SELF_KILL = textwrap.dedent("""
    import os, signal, sys
    from ptzcal.cli import signals
    from ptzcal.io import atomic
    signals.install()
    signals.set_phase("running")
    try:
        with atomic.output_session():
            atomic.write_text(sys.argv[1], "half a result\\n")
            os.kill(os.getpid(), signal.SIGTERM)
            signal.pause()
    except signals.Interrupted as exc:  # what the CLI's group does with it
        print(f"ptzcal: {exc.what}; no output file written", file=sys.stderr)
        sys.exit(exc.exit_code)
""")


def test_sigterm_inside_a_session_deletes_staged_outputs(tmp_path):
    proc = subprocess.run([sys.executable, "-c", SELF_KILL, str(tmp_path / "out.yaml")], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM
    assert proc.stderr.strip() == "ptzcal: terminated (SIGTERM); no output file written"
    assert os.listdir(tmp_path) == []


def test_sigterm_to_a_running_command_leaves_no_file(tmp_path):
    subprocess.run([sys.executable, "-m", "ptzcal", "synth", "rig", "--points", "30000", "-o", "big.txt"],
                   cwd=tmp_path, check=True, timeout=120)
    proc = subprocess.Popen([sys.executable, "-m", "ptzcal", "estimate", "big.txt", "--ransac", "3",
                             "-o", "out.yaml"], cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)  # inside the estimate (it takes about 3 s here)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    left = sorted(os.listdir(tmp_path))
    if proc.returncode == 0:  # finished before the signal (a very fast machine): the output is whole
        assert left == ["big.txt", "out.yaml"] and "camera_matrix" in (tmp_path / "out.yaml").read_text()
    else:
        assert proc.returncode == 128 + signal.SIGTERM, err
        assert left == ["big.txt"], left
        assert "Traceback" not in err


def test_warnings_are_on_stderr_and_in_the_output(runner, cli, tmp_path):
    # a camera with skew decomposed by the Trucco steps (no skew in that model): warned about, in both places
    m = tmp_path / "skewed.P"
    m.write_text("1000 80 640 100\n0 1000 480 200\n0 0 1 5\n")
    out = tmp_path / "dec.yaml"
    res = runner.invoke(cli, ["decompose", str(m), "-o", str(out)])
    assert res.exit_code == 0, res.stderr
    said = [ln for ln in res.stderr.splitlines() if ln]
    assert said and all(ln.startswith("ptzcal: warning: ") for ln in said)
    listed = yaml.safe_load(out.read_text())["warnings"]
    assert [f"ptzcal: warning: {w}" for w in listed] == said
    assert any("from orthonormal" in w for w in listed)


def test_interrupt_leaves_no_file_and_exits_130(runner, cli, tmp_path, monkeypatch):
    import ptzcal.geometry.dlt as dlt

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(dlt, "estimate", interrupted)
    res = runner.invoke(cli, ["estimate", str(RIG), "-o", str(tmp_path / "e.yaml")])
    assert res.exit_code == 130
    assert res.stderr.strip() == "ptzcal: interrupted; no output file written"
    assert os.listdir(tmp_path) == []


def test_a_failure_prints_only_its_error_line(runner, cli, tmp_path, monkeypatch):
    import warnings

    import ptzcal.geometry.dlt as dlt
    from ptzcal.errors import EstimationError, PtzcalWarning

    def warns_then_fails(*args, **kwargs):
        warnings.warn("a warning on the way", PtzcalWarning, stacklevel=1)
        warnings.warn("numpy-style noise", RuntimeWarning, stacklevel=1)
        raise EstimationError("did not converge")

    monkeypatch.setattr(dlt, "estimate", warns_then_fails)
    res = runner.invoke(cli, ["estimate", str(RIG)])
    assert res.exit_code == 1
    assert res.stderr.splitlines() == [f"ptzcal: error: {RIG}: did not converge"]


def test_other_libraries_warnings_only_with_debug(runner, cli, monkeypatch):
    import warnings

    import ptzcal.geometry.dlt as dlt

    real = dlt.estimate

    def noisy(*args, **kwargs):
        warnings.warn("numpy-style noise", RuntimeWarning, stacklevel=1)
        return real(*args, **kwargs)

    monkeypatch.setattr(dlt, "estimate", noisy)
    quiet = runner.invoke(cli, ["estimate", str(RIG)])
    assert quiet.exit_code == 0 and quiet.stderr == ""
    loud = runner.invoke(cli, ["--debug", "estimate", str(RIG)])
    assert loud.exit_code == 0 and "RuntimeWarning: numpy-style noise" in loud.stderr
