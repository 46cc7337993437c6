"""docs/world.md: its shell examples run in order in one folder (``ptzcal`` is ``python -m ptzcal`` of this
checkout), then its Python example, and the registered mount is the example's truth."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "world.md"


def blocks(kind: str) -> list[str]:
    return re.findall(rf"```{kind}\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)


def shell_script() -> str:
    """The console blocks as one bash script (docs/testing.md's convention: ``$ `` lines are commands, the
    rest here-document lines; ``# exit N (note)`` marks a refusal, run as ``|| echo "note"``)."""
    lines = []
    for line in "".join(blocks("console")).splitlines():
        line = line[2:] if line.startswith("$ ") else line
        m = re.match(r"^(.*?)\s*#\s*exit\s+\d+\s*\((.*)\)\s*$", line)
        lines.append(f'{m.group(1)} || echo "{m.group(2)}"' if m else line)
    return "\n".join(lines) + "\n"


def test_world_doc_examples_run(tmp_path):
    pytest.importorskip("pyproj")  # the example registers a geographic origin and writes longitude/latitude
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    script = f'set -e\nptzcal() {{ "{sys.executable}" -m ptzcal "$@"; }}\n' + shell_script()
    r = subprocess.run(["bash", "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "refused: above the horizon" in r.stdout
    for name in ("mounted.yaml", "footprint.geojson", "footprint.png", "follow.csv", "follow.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    from ptzcal.io.camera_files import load_model

    mount = load_model(tmp_path / "mounted.yaml").mount
    assert np.abs(mount.position - [12.0, -7.0, 9.5]).max() < 0.05  # 0.3 px noise in the example's pixels
    py = subprocess.run([sys.executable, "-c", blocks("python")[0]], cwd=tmp_path, env=env, capture_output=True,
                        text=True, timeout=600)
    assert py.returncode == 0, py.stderr
