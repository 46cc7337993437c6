"""Every shell example in README.md and docs/*.md runs, so that none can go stale.

The convention (written for authors in docs/testing.md, "Examples in the docs"):

- A fenced block tagged ``console`` is run; its lines that start with ``$ `` are commands (a line ending in
  ``\\`` continues on the next), every other line is output shown to the reader and is not compared.
  Blocks tagged ``text`` (a synopsis, an output), ``python``, ``yaml``, ``json`` ... are not run;
  ``sh``/``bash``/``shell`` and untagged blocks are refused, so that a shell example cannot be left out by
  accident.
- Each document runs in its own temporary folder, block after block (later blocks may use earlier blocks'
  files). The folder holds a copy of the repository's ``samples/`` and ``photo.png`` (a seeded 1280x960
  texture that stands in for a photograph); ``../shared/data`` is the real data folder when it exists.
- A command exits 0 unless its line ends with ``# exit N``. ``ptzcal`` runs in-process through click's
  CliRunner (``python -m ptzcal`` too); ``pip install ...`` is skipped (the test runs from the checkout) and
  ``pytest`` is skipped (it is this suite); other programs (``cp``, ``ls``) run as subprocesses.
  ``|``, ``&&``, ``> FILE``, ``< FILE``, ``2> FILE``, ``<<'EOF'`` here-documents, ``NAME=value`` prefixes and
  globs are understood.
- ``<!-- docs-test: skip REASON -->`` on the line before a block skips it (the reason is required);
  a block whose commands name ``../shared/data`` is skipped when the data is absent (CI).
- ``<!-- docs-test: setup`` ... ``-->`` holds ``$ `` commands that run at that place but are hidden
  from the reader (to make the files an example names).
"""

from __future__ import annotations

import glob
import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared"
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
RUN_TAGS = {"console"}
REFUSED_TAGS = {"", "sh", "bash", "shell", "zsh"}

_FENCE = re.compile(r"^```([\w+-]*)[ \t]*$")
_SKIP = re.compile(r"^<!--\s*docs-test:\s*skip\b(.*?)-->\s*$")
_SETUP = re.compile(r"^<!--\s*docs-test:\s*setup\s*$")
_EXIT = re.compile(r"#\s*exit\s+(\d+)\b")


@dataclass
class Block:
    """One fenced block (or hidden setup) of a document: where it starts, its tag and its commands."""

    path: Path
    line: int
    tag: str
    commands: list[tuple[int, str, str | None]] = field(default_factory=list)  # (line number, command, heredoc)
    skip: str | None = None


_HEREDOC = re.compile(r"<<-?\s*(['\"]?)(\w+)\1")


def _commands(lines: list[str], first_line: int) -> list[tuple[int, str, str | None]]:
    out, pending, start, heredoc = [], None, 0, None
    for k, raw in enumerate(lines):
        if heredoc is not None:  # the lines of a here-document, up to its end word
            tag, body = heredoc
            if raw.strip() == tag:
                out[-1] = (*out[-1][:2], "".join(line + "\n" for line in body))
                heredoc = None
            else:
                body.append(raw)
            continue
        if pending is not None:
            pending += " " + raw.strip()
        elif raw.startswith("$ "):
            pending, start = raw[2:].strip(), first_line + k
        else:
            continue
        if pending.endswith("\\"):
            pending = pending[:-1].rstrip()
            continue
        m = _HEREDOC.search(pending)
        out.append((start, pending[:m.start()] + pending[m.end():] if m else pending, None))
        heredoc = (m.group(2), []) if m else None
        pending = None
    return out


def parse(path: Path) -> list[Block]:
    """The fenced blocks and hidden setups of a Markdown file, in order."""
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks, k, skip = [], 0, None
    while k < len(lines):
        line = lines[k]
        m_skip, m_fence = _SKIP.match(line), _FENCE.match(line)
        if m_skip:
            skip = m_skip.group(1).strip()
            assert skip, f"{path.name}:{k + 1}: docs-test: skip needs a reason"
        elif _SETUP.match(line):
            end = next(j for j in range(k + 1, len(lines)) if lines[j].strip() == "-->")
            blocks.append(Block(path, k + 1, "setup", _commands(lines[k + 1:end], k + 2)))
            k = end
        elif m_fence:
            end = next(j for j in range(k + 1, len(lines)) if lines[j].startswith("```"))
            blocks.append(Block(path, k + 1, m_fence.group(1), _commands(lines[k + 1:end], k + 2), skip))
            skip, k = None, end
        elif line.strip():
            skip = None  # a skip marker applies to the block right after it only
        k += 1
    return blocks


def _photo(folder: Path) -> None:
    import cv2
    from scipy.ndimage import gaussian_filter

    rng = np.random.default_rng(20261216)
    noise = gaussian_filter(rng.random((960, 1280)), 2.0)
    gray = (255 * (noise - noise.min()) / np.ptp(noise)).astype(np.uint8)
    cv2.imwrite(str(folder / "photo.png"), gray)


@pytest.fixture(scope="module")
def photo_png(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("photo")
    _photo(d)
    return d / "photo.png"


def run_folder(tmp: Path, photo: Path) -> Path:
    """``tmp/repo`` with the samples and photo.png; ``tmp/shared`` links to the real data when present."""
    repo = tmp / "repo"
    shutil.copytree(ROOT / "samples", repo / "samples")
    shutil.copy(photo, repo / "photo.png")
    if SHARED.exists():
        (tmp / "shared").symlink_to(SHARED, target_is_directory=True)
    return repo


def _expand(tokens: list[str], cwd: Path) -> list[str]:
    out = []
    for t in tokens:
        hits = sorted(glob.glob(t, root_dir=cwd)) if re.search(r"[*?\[]", t) else []
        out.extend(hits or [t])
    return out


def _stage(argv: list[str]):
    """Split ``argv`` of one pipeline stage into (env, argv, stdin file, stdout file, stderr file)."""
    env, redirect = {}, {"<": None, ">": None, "2>": None}
    while argv and re.match(r"^[A-Z_][A-Z0-9_]*=", argv[0]):
        name, _, value = argv.pop(0).partition("=")
        env[name] = value
    rest = []
    it = iter(argv)
    for t in it:
        if t in redirect:
            redirect[t] = next(it)
        else:
            rest.append(t)
    return env, rest, redirect["<"], redirect[">"], redirect["2>"]


def _invoke(argv: list[str], stdin: bytes | None, env: dict, cwd: Path) -> tuple[int, bytes, str]:
    from click.testing import CliRunner

    from ptzcal.cli.main import cli

    if argv[:3] == ["python", "-m", "ptzcal"]:
        argv = ["ptzcal", *argv[3:]]
    if argv[0] == "ptzcal":
        res = CliRunner().invoke(cli, argv[1:], input=stdin, env=env, catch_exceptions=True)
        if res.exception is not None and not isinstance(res.exception, SystemExit):
            raise res.exception
        return res.exit_code, res.stdout_bytes, res.stderr
    if argv[0] == "python":
        argv = [sys.executable, *argv[1:]]
    proc = subprocess.run(argv, cwd=cwd, input=stdin, capture_output=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(ROOT), **env})
    return proc.returncode, proc.stdout, proc.stderr.decode(errors="replace")


def run_command(command: str, cwd: Path, heredoc: str | None = None) -> list[str]:
    """Run one documented command line in ``cwd`` (``heredoc``: the standard input its ``<<EOF`` gave); return
    the problems found (empty when it ran as promised)."""
    m = _EXIT.search(command)
    expected = int(m.group(1)) if m else 0
    tokens = shlex.split(command, comments=True)
    problems = []
    for argv in _split(tokens, "&&"):
        if not argv or argv[0] == "pytest" or argv[:2] == ["pip", "install"]:
            continue
        stdin, heredoc = (None if heredoc is None else heredoc.encode()), None
        stages = [list(g) for g in _split(argv, "|")]
        for k, stage in enumerate(stages):
            env, args, src, dst, err_dst = _stage(stage)
            args = _expand(args, cwd)
            if src is not None:
                stdin = (cwd / src).read_bytes()
            code, stdout, stderr = _invoke(args, stdin, env, cwd)
            want = expected if k == len(stages) - 1 else 0
            if code != want or "internal error" in stderr or "Traceback" in stderr:
                problems.append(f"`{' '.join(args)}` exited {code} (expected {want}): {stderr.strip()[-600:]}")
            if dst is not None:
                (cwd / dst).write_bytes(stdout)
            if err_dst is not None:
                (cwd / err_dst).write_text(stderr)
            stdin = stdout
        if problems:
            break
    return problems


def _split(seq: list[str], sep: str):
    group = []
    for t in seq:
        if t == sep:
            yield group
            group = []
        else:
            group.append(t)
    yield group


def run_document(path: Path, cwd: Path) -> tuple[int, list[str], list[str]]:
    """Run every runnable block of ``path`` in ``cwd``: (commands run, problems, skip reasons)."""
    ran, problems, skipped = 0, [], []
    old = Path.cwd()
    os.chdir(cwd)
    try:
        for block in parse(path):
            if block.tag not in RUN_TAGS | {"setup"}:
                continue
            where = f"{path.name}:{block.line}"
            if block.skip is not None:
                skipped.append(f"{where}: {block.skip}")
                continue
            if not SHARED.exists() and any("../shared/data" in c for _, c, _ in block.commands):
                skipped.append(f"{where}: needs ../shared/data")
                continue
            for line, command, heredoc in block.commands:
                found = run_command(command, cwd, heredoc)
                ran += 1
                problems += [f"{path.name}:{line}: {p}" for p in found]
                if found:
                    return ran, problems, skipped  # later commands depend on this one
    finally:
        os.chdir(old)
    return ran, problems, skipped


@pytest.mark.parametrize("path", DOCUMENTS, ids=lambda p: p.name)
def test_every_block_is_tagged(path):
    refused = [f"{path.name}:{b.line}" for b in parse(path) if b.tag in REFUSED_TAGS]
    assert not refused, (f"fenced blocks without a language or tagged sh/bash/shell at {refused}: tag a shell "
                         "example ```console (with `$ ` command lines; it is run) or a synopsis ```text "
                         "(see docs/testing.md)")


@pytest.mark.parametrize("path", [p for p in DOCUMENTS if any(b.tag in RUN_TAGS for b in parse(p))],
                         ids=lambda p: p.name)
def test_shell_examples_run(path, tmp_path, photo_png):
    ran, problems, skipped = run_document(path, run_folder(tmp_path, photo_png))
    assert not problems, "\n".join(problems)
    if not ran:
        pytest.skip("; ".join(skipped))


def test_quick_start_is_the_ci_command():
    """README's ``## Quick start``: one code block, two commands (install + run on the sample; the test
    command), and .ci/run runs exactly that second line."""
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    start = lines.index("## Quick start") + 1
    end = next((k + 1 for k in range(start, len(lines)) if lines[k].startswith("## ")), len(lines))
    in_section = [b for b in parse(ROOT / "README.md") if start < b.line < end]
    fences = sum(line.startswith("```") for line in lines[start:end])
    assert fences == 2 and len(in_section) == 1, "## Quick start must hold exactly one code block"
    commands = [c for _, c, _ in in_section[0].commands]
    assert len(commands) == 2, commands
    assert commands[0].startswith("pip install ") and "ptzcal" in commands[0] and "samples/" in commands[0]
    assert commands[1] == "pip install '.[test]' && pytest"
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()
    assert ci[-1] == commands[1], ".ci/run must end with the README's test command"


# ---- the runner itself: a broken example must fail


def test_runner_reports_a_failing_command(tmp_path, photo_png):
    doc = tmp_path / "doc.md"
    doc.write_text("# x\n\n```console\n$ ptzcal estimate samples/rig.txt -o est.yaml\n"
                   "$ ptzcal decompose nothere.yaml\n```\n", encoding="utf-8")
    ran, problems, _ = run_document(doc, run_folder(tmp_path, photo_png))
    assert ran == 2 and len(problems) == 1 and "doc.md:5" in problems[0] and "exited 1" in problems[0]


def test_runner_pipes_redirects_exit_codes_and_setup(tmp_path, photo_png):
    doc = tmp_path / "doc.md"
    doc.write_text("<!-- docs-test: setup\n$ cat > r.txt <<'EOF'\n" + (ROOT / "samples" / "rig.txt").read_text()
                   + "EOF\n-->\n\n```console\n"
                   "$ ptzcal estimate r.txt \\\n    | ptzcal decompose - > dec.yaml\n"
                   "fx: 1000.1\n$ ptzcal decompose missing.yaml  # exit 1\n```\n\n"
                   "<!-- docs-test: skip needs a camera on the network -->\n```console\n$ ptzcal nonsense\n```\n",
                   encoding="utf-8")
    cwd = run_folder(tmp_path, photo_png)
    ran, problems, skipped = run_document(doc, cwd)
    skip_line = 14 + len((ROOT / "samples" / "rig.txt").read_text().splitlines())  # after the here-document
    assert (ran, problems) == (3, []) and skipped == [f"doc.md:{skip_line}: needs a camera on the network"]
    assert (cwd / "r.txt").read_text() == (ROOT / "samples" / "rig.txt").read_text()
    assert "camera_center" in (cwd / "dec.yaml").read_text()


def test_runner_refuses_an_untagged_shell_block(tmp_path):
    doc = tmp_path / "doc.md"
    doc.write_text("```sh\nptzcal estimate rig.txt\n```\n", encoding="utf-8")
    assert [b.tag for b in parse(doc)] == ["sh"] and "sh" in REFUSED_TAGS
