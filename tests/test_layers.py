"""The layers hold (issue 13): no import cycle between io/text.py and io/camera_files.py, and geometry imports
nothing above it (the model, io, the CLI)."""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parent.parent / "ptzcal"


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports (also inside functions), as absolute ``ptzcal.`` names."""
    tree = ast.parse(path.read_text())
    package = ".".join(path.relative_to(PKG.parent).with_suffix("").parts[:-1])
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = package.split(".")
            base = base[: len(base) - node.level + 1] if node.level else []
            out.add(".".join([*base, node.module] if node.module else base))
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def test_text_does_not_import_camera_files():
    assert not any(m.startswith("ptzcal.io.camera_files") for m in _imports(PKG / "io" / "text.py"))


def test_geometry_imports_nothing_above_it():
    for path in (PKG / "geometry").glob("*.py"):
        above = {m for m in _imports(path) if m.startswith(("ptzcal.model", "ptzcal.io", "ptzcal.cli"))}
        assert not above, f"{path.name} imports {sorted(above)}"


def test_one_distortion_table():
    from ptzcal import model
    from ptzcal.geometry import camera

    assert model.DISTORTION_MODELS is camera.DISTORTION_MODELS  # re-exported, not copied
    for path in PKG.rglob("*.py"):
        if path.name != "camera.py":
            assert '"rational_polynomial": (' not in path.read_text(), path
