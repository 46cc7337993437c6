"""The track CSV: one row per video frame, written by ``ptzcal track`` and (as the truth) by ``ptzcal synth video``.

Columns (``TRACK_COLUMNS``): ``frame, time_s, pan_deg, tilt_deg, roll_deg, focal_px,
pan_se_deg, tilt_se_deg, roll_se_deg, focal_se_px, inliers, rms_px, status``. Numbers with up to 10 significant
digits; a lost frame has empty pose and error cells. Written atomically.

>>> import os, tempfile
>>> p = os.path.join(tempfile.mkdtemp(), "t.csv")
>>> write_track_csv(p, [{"frame": 0, "time_s": 0.0, "pan_deg": 1.5, "status": "keyframe"}])
>>> read_track_csv(p)[0]["pan_deg"], read_track_csv(p)[0]["status"]
(1.5, 'keyframe')
"""

from __future__ import annotations

import math

from ..errors import InputError

#: columns of a track CSV, in order
TRACK_COLUMNS = ("frame", "time_s", "pan_deg", "tilt_deg", "roll_deg", "focal_px", "pan_se_deg", "tilt_se_deg",
                 "roll_se_deg", "focal_se_px", "inliers", "rms_px", "status")


def _columns():
    return TRACK_COLUMNS


def _cell(v) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    if isinstance(v, float):
        return f"{v:.10g}"
    return str(v)


def track_csv_text(rows) -> str:
    cols = _columns()
    lines = [",".join(cols)]
    lines += [",".join(_cell(r.get(c)) for c in cols) for r in rows]
    return "\n".join(lines) + "\n"


def write_track_csv(path, rows) -> None:
    """Write ``rows`` (dicts with the track columns; missing cells empty) to ``path`` atomically."""
    from .atomic import write_text

    write_text(path, track_csv_text(rows))


def read_track_csv(path) -> list[dict]:
    """Rows of a track CSV as dicts (numbers as float, ``frame`` and ``inliers`` as int, empty cells as nan).

    InputError naming the file and line for a missing column or a cell that is not a number."""
    from .text import read_text, source_name

    source = source_name(path)
    lines = [ln for ln in read_text(path).splitlines() if ln.strip()]
    if not lines:
        raise InputError("empty track CSV", source=source)
    head = [c.strip() for c in lines[0].split(",")]
    missing = [c for c in ("frame", "time_s", "pan_deg", "tilt_deg", "focal_px", "status") if c not in head]
    if missing:
        raise InputError(f"not a track CSV: no column {', '.join(missing)}", source=source, line=1)
    rows = []
    for lineno, line in enumerate(lines[1:], start=2):
        cells = line.split(",")
        if len(cells) != len(head):
            raise InputError(f"expected {len(head)} cells, got {len(cells)}", source=source, line=lineno)
        row = {}
        for name, cell in zip(head, cells, strict=True):
            cell = cell.strip()
            if name == "status":
                row[name] = cell
                continue
            try:
                row[name] = float(cell) if cell else float("nan")
            except ValueError:
                raise InputError(f"column {name}: {cell!r} is not a number", source=source, line=lineno) from None
            if name in ("frame", "inliers") and math.isfinite(row[name]):
                row[name] = int(row[name])
        rows.append(row)
    return rows


__all__ = ["TRACK_COLUMNS", "read_track_csv", "track_csv_text", "write_track_csv"]
