"""The layers of docs/architecture.md hold: each package imports only the layers below it, and only the CLI
imports click."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "ptzcal"

#: layer -> the ptzcal modules it may import (prefixes), besides itself
ALLOWED = {
    "geometry": ("errors", "geometry"),
    "model": ("errors", "geometry"),
    "io": ("", "errors", "geometry", "model", "io"),  # "" is ptzcal itself (__version__)
}


def _ptzcal_imports(path: Path) -> list[tuple[int, str, str]]:
    """(line, imported ptzcal module relative to the package, top-level name) of every import in the file."""
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = parts[:len(parts) - node.level]
                mod = ".".join((*base, node.module) if node.module else base)
                out.append((node.lineno, mod, "ptzcal"))
            elif node.module:
                out.append((node.lineno, node.module, node.module.split(".")[0]))
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name, a.name.split(".")[0]) for a in node.names]
    return out


def _layer(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


FILES = sorted(PACKAGE.rglob("*.py"))


def violations(path: Path, imports) -> list[str]:
    """The imports of ``path`` (from :func:`_ptzcal_imports`) that reach above its layer."""
    allowed = ALLOWED[_layer(path)]
    return [f"{path.name}:{line}: {mod}" for line, mod, top in imports
            if top == "ptzcal" and mod and not any(mod == a or mod.startswith(a + ".") for a in allowed if a)]


@pytest.mark.parametrize("path", [p for p in FILES if _layer(p) in ALLOWED],
                         ids=lambda p: str(p.relative_to(PACKAGE)))
def test_a_layer_imports_only_the_layers_below(path):
    bad = violations(path, _ptzcal_imports(path))
    assert not bad, bad


def test_only_the_cli_imports_click():
    bad = [f"{p.relative_to(PACKAGE)}:{line}" for p in FILES if _layer(p) != "cli"
           for line, _, top in _ptzcal_imports(p) if top == "click"]
    assert not bad, bad


def test_the_checker_sees_an_upward_import():
    module = PACKAGE / "geometry" / "camera.py"
    assert violations(module, [(3, "io.text", "ptzcal"), (4, "errors", "ptzcal"), (5, "geometry.validate", "ptzcal")]) \
        == ["camera.py:3: io.text"]
    imports = [(1, "", "ptzcal"), (2, "model", "ptzcal"), (3, "cli.options", "ptzcal")]
    found = violations(PACKAGE / "io" / "text.py", imports)
    assert found == ["text.py:3: cli.options"]


def test_no_public_name_is_also_a_submodule():
    # ptzcal's public names are bound lazily (ptzcal.__getattr__); importing a submodule of the same name (as
    # ptzcal/track.py was, beside the function ptzcal.track) sets the package attribute to the module, after
    # which `ptzcal.track(...)` raised "'module' object is not callable" or `import ptzcal.track as t` gave
    # the function, depending on what had been imported first
    import ptzcal

    submodules = {p.stem for p in PACKAGE.glob("*.py")} | {p.name for p in PACKAGE.iterdir() if p.is_dir()}
    clash = sorted(set(ptzcal._LAZY) & submodules)
    assert not clash, clash


def test_ptzcal_track_is_the_function_after_the_tracking_module_is_imported():
    import subprocess
    import sys

    code = ("import ptzcal.tracking, ptzcal.cli.track, ptzcal\n"
            "assert ptzcal.track is ptzcal.tracking.track, ptzcal.track\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=PACKAGE.parent, timeout=120)
    assert proc.returncode == 0, proc.stderr
