"""A small synthetic fleet on disk, shared by the fleet tests (rendered from the repository's own photo)."""

from __future__ import annotations

import csv
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PHOTO = ROOT / "tests" / "regression" / "inputs" / "pair_view1.png"


def make_fleet_dir(folder: Path, n_cameras: int = 5, broken: int = 3, seed: int = 3) -> dict:
    """Write a fleet of ``n_cameras`` x 2 presets (320x240, f 330 px) into ``folder``; return its paths."""
    from ptzcal.io.fleet_files import write_synth_fleet
    from ptzcal.io.images import read_image
    from ptzcal.synth.fleet import make_fleet

    fleet = make_fleet(read_image(PHOTO, gray=False), n_cameras, seed=seed, size=(320, 240), focal_px=330.0,
                       broken=broken, drifted_fraction=0.4)
    return write_synth_fleet(folder, fleet)


def read_csv(path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def by_key(rows) -> dict:
    return {(r["camera"], r["preset"]): r for r in rows}
