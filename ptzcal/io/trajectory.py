"""PTZ trajectories as text: recorded ones read (rows ``[name] pan_deg tilt_deg focal_px``), planned ones written.

:func:`write_trajectory_csv` writes a planned move (:class:`ptzcal.geometry.kinematics.Trajectory`) as the CSV
of ``ptzcal center --trajectory`` (columns in docs/aiming.md).


The format of the UBC basketball PTZ data (``../shared/data/ptz-basketball/seq*.txt``): free-text header
lines, then one row per frame with an image name and the camera's pan (deg), tilt (deg) and focal length (px).
A first column that is not a number is taken as the frame's name; ``#`` starts a comment.

>>> import tempfile, os
>>> p = os.path.join(tempfile.mkdtemp(), "seq.txt")
>>> _ = open(p, "w").write("header\\nimages/1.jpg 0.5 -11.4 1919.1\\nimages/2.jpg -2.6 -12.4 1908.5\\n")
>>> read_trajectory(p)[2].tolist()
[1919.1, 1908.5]
"""

from __future__ import annotations

import io

import numpy as np

from ..errors import InputError
from ..geometry.limits import MAX_ANGLE_DEG
from ..geometry.rotations import MAX_TILT_DEG, wrap_deg
from ..model import MAX_PIXEL_VALUE, MIN_FOCAL_PX
from .atomic import write_text
from .text import read_text, source_name

#: a pan or tilt beyond this (degrees) is a broken row, not a camera


def _floats(cells):
    try:
        return [float(c) for c in cells]
    except ValueError:
        return None


def read_trajectory(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pan_deg, tilt_deg, focal_px) arrays (N,) from ``path`` (or ``-``); header lines before the data are skipped.

    InputError naming the file and line for a malformed data row, a non-finite value, a focal length outside
    MIN_FOCAL_PX..MAX_PIXEL_VALUE (``ptzcal.model``), a pan beyond MAX_ANGLE_DEG, a tilt beyond
    +-90 deg (``rotations.MAX_TILT_DEG``), or < 2 frames.
    """
    source = source_name(path)
    rows, seen = [], False
    for lineno, raw in enumerate(read_text(path).splitlines(), start=1):
        cells = raw.split("#", 1)[0].replace(",", " ").split()
        if not cells:
            continue
        vals = _floats(cells) if len(cells) == 3 else _floats(cells[1:]) if len(cells) == 4 else None
        if vals is None:
            if seen:
                raise InputError("expected a row `[name] pan_deg tilt_deg focal_px`", source=source, line=lineno)
            continue  # header text
        if not all(np.isfinite(vals)) or vals[2] <= 0:
            raise InputError(f"pan, tilt must be finite and focal > 0, got {vals}", source=source, line=lineno)
        if abs(vals[0]) > MAX_ANGLE_DEG or abs(vals[1]) > MAX_TILT_DEG \
                or not MIN_FOCAL_PX <= vals[2] <= MAX_PIXEL_VALUE:
            raise InputError(f"pan, tilt must be within +-{MAX_ANGLE_DEG:g} and +-{MAX_TILT_DEG:g} deg (a tilt is at "
                             f"most straight up or down) and focal within {MIN_FOCAL_PX:g}..{MAX_PIXEL_VALUE:g} px, "
                             f"got {vals}", source=source, line=lineno)
        seen = True
        rows.append(vals)
    if len(rows) < 2:
        raise InputError(f"a trajectory needs at least 2 frames, got {len(rows)}", source=source)
    a = np.asarray(rows, dtype=np.float64)
    return a[:, 0], a[:, 1], a[:, 2]


#: the columns of :func:`write_trajectory_csv` (degrees, deg/s, seconds, pixels)
TRAJECTORY_COLUMNS = ("t", "pan_deg", "tilt_deg", "pan_rate", "tilt_rate", "u", "v", "input_pan", "input_tilt")


def write_trajectory_csv(path, trajectory, track_px) -> None:
    """Write a sampled head move as CSV (atomically): :data:`TRAJECTORY_COLUMNS`, one row per sample.

    ``trajectory``: a :class:`ptzcal.geometry.kinematics.Trajectory` (radians); pan is written wrapped to
    (-180, 180] deg, rates in deg/s. ``track_px`` (n + 1, 2): where the target pixel is in the image at each
    sample (NaN once it is behind the camera).
    """
    track = np.asarray(track_px, dtype=np.float64).reshape(len(trajectory.t), 2)
    table = np.column_stack([trajectory.t, wrap_deg(np.degrees(trajectory.pan)), np.degrees(trajectory.tilt),
                             np.degrees(trajectory.pan_rate), np.degrees(trajectory.tilt_rate), track,
                             trajectory.inputs])
    buf = io.StringIO()
    np.savetxt(buf, table, delimiter=",", fmt="%.10g", comments="", header=",".join(TRAJECTORY_COLUMNS))
    write_text(path, buf.getvalue())
