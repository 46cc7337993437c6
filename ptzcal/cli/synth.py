"""``ptzcal synth``: reproducible synthetic data sets. One module per subcommand (``synth_<name>.py``)."""

from __future__ import annotations

import click

from .main import LazyGroup

SUBCOMMANDS = {
    "rig": "synth_rig:rig",
    "sweep": "synth_sweep:sweep",
    "pair": "synth_pair:pair",
    "video": "synth_video:video",
    "fleet": "synth_fleet:fleet",
}
SUBHELP = {
    "sweep": "A PTZ sweep: commanded device units and zoom per frame, true angles and intrinsics, matches.",
    "rig": "A known camera viewing a non-planar 3D rig: points file and truth file.",
    "pair": "View 2 of a real photograph after a known pan/tilt (exact K R K^-1), and a truth file.",
    "video": "A PTZ video over a real photograph (pure rotations and zoom, occluders, cuts) and its truth CSV.",
}


@click.group(cls=LazyGroup, lazy=SUBCOMMANDS, lazy_help=SUBHELP)
def synth():
    """Make reproducible synthetic data sets (use --seed)."""
