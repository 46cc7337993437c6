"""``ptzcal --help`` and every command's ``--help`` start without importing OpenCV or SciPy."""

from __future__ import annotations

import subprocess
import sys

from tests.conftest import ROOT

_PROBE = r"""
import contextlib, io, sys
from ptzcal.cli.main import COMMANDS, cli
from ptzcal.cli.synth import SUBCOMMANDS
helps = [[]] + [[name] for name in COMMANDS] + [["synth", name] for name in SUBCOMMANDS]
helps += [["model", name] for name in ("init", "add-zoom", "fit-units", "show")]
for args in helps:
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            cli.main([*args, "--help"], prog_name="ptzcal", standalone_mode=False)
        except SystemExit:
            pass
heavy = sorted(m for m in ("cv2", "scipy") if m in sys.modules)
print(len(helps), " ".join(heavy) or "none")
"""


def test_help_of_every_command_imports_neither_cv2_nor_scipy():
    out = subprocess.run([sys.executable, "-c", _PROBE], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    count, heavy = out.stdout.split(maxsplit=1)
    assert int(count) >= 14 and heavy.strip() == "none"


def test_an_unexpected_exception_is_one_line_and_debug_shows_it(runner, cli, monkeypatch):
    def broken(*args, **kw):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr("ptzcal.io.matrices.read_camera_matrix", broken)
    res = runner.invoke(cli, ["decompose", "x.txt"])
    assert res.exit_code == 1 and "Traceback" not in res.stderr
    assert res.stderr == ("ptzcal: internal error: ZeroDivisionError: float division by zero (this is a bug in "
                          "ptzcal; --debug shows the traceback)\n")
    res = runner.invoke(cli, ["--debug", "decompose", "x.txt"])
    assert isinstance(res.exception, ZeroDivisionError)
    # click's own exits still pass through: usage errors exit 2, --help exits 0
    assert runner.invoke(cli, ["decompose"]).exit_code == 2
    assert runner.invoke(cli, ["decompose", "--help"]).exit_code == 0
