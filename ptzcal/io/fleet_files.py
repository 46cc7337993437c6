"""Fleet files: the manifest of drift-check jobs (CSV or YAML) and the report written as results arrive.

Manifest: a CSV with the header ``camera,preset,reference,current`` and optional ``model``, ``zoom`` and
``preset_tilt_deg`` (the absolute tilt of the preset, so that drift is measured in head angles) columns, or a
YAML/JSON list of mappings with the same keys. ``reference``, ``current`` and ``model`` are paths relative to
the manifest's folder (absolute paths and ``http(s)://`` / ``file://`` URLs are taken as they are: the worker
reads them). Every column is used or the manifest is refused naming it.

Report: a CSV with :data:`REPORT_COLUMNS`, one row per job, appended and flushed as each job finishes, so a
crash or ^C loses nothing finished; :func:`read_report` reads it back (a last line cut short by a crash is
dropped, so that ``--resume`` runs that job again).

>>> import os, tempfile
>>> d = tempfile.mkdtemp()
>>> _ = open(os.path.join(d, "m.csv"), "w").write("camera,preset,reference,current\\ncam1,1,a.png,b.png\\n")
>>> [(j.camera, j.preset, os.path.basename(j.current)) for j in read_manifest(os.path.join(d, "m.csv"))]
[('cam1', '1', 'b.png')]
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
from dataclasses import dataclass

from ..errors import InputError
from .text import looks_structured, read_text, source_name

MANIFEST_COLUMNS = ("camera", "preset", "reference", "current")  # required
MANIFEST_OPTIONAL = ("model", "zoom", "preset_tilt_deg")
REPORT_COLUMNS = ("camera", "preset", "status", "pan_deg", "tilt_deg", "zoom_ratio", "pan_se_deg", "tilt_se_deg",
                  "inliers", "coverage", "message")
STATUSES = ("ok", "drifted", "failed")
URL_SCHEMES = ("http://", "https://", "file://")


@dataclass(frozen=True)
class FleetJob:
    """One drift check: the reference and tonight's frame of one camera preset (plain strings: picklable,
    cheap to send to a worker). ``model``: a camera or PTZ model file, ``zoom`` its zoom reading."""

    camera: str
    preset: str
    reference: str
    current: str
    model: str | None = None
    zoom: float | None = None
    preset_tilt_deg: float = 0.0
    where: str = ""  # "manifest.csv:3": for messages

    @property
    def key(self) -> tuple[str, str]:
        return (self.camera, self.preset)


def is_url(ref: str) -> bool:
    return ref.lower().startswith(URL_SCHEMES)


def _resolve(ref: str, folder: str) -> str:
    return ref if is_url(ref) or os.path.isabs(ref) else os.path.normpath(os.path.join(folder, ref))


def absolute(job: FleetJob) -> FleetJob:
    """The job with absolute paths (for workers that do not share this process's working folder)."""
    from dataclasses import replace

    def a(ref):
        return ref if ref is None or is_url(ref) else os.path.abspath(ref)

    return replace(job, reference=a(job.reference), current=a(job.current), model=a(job.model))


def read_manifest(path) -> list[FleetJob]:
    """The jobs of a manifest file (CSV or YAML/JSON list); InputError naming the file and line or entry."""
    text = read_text(path)
    source = source_name(path)
    folder = os.path.dirname(str(path)) if source != "<stdin>" else ""  # paths stay as relative as the manifest's
    rows = _yaml_rows(text, source) if _is_yaml_list(text) else _csv_rows(text, source)
    jobs = [_job(row, where, folder) for where, row in rows]
    if not jobs:
        raise InputError("the manifest lists no jobs", source=source)
    seen: dict[tuple[str, str], str] = {}
    for job in jobs:
        if job.key in seen:
            raise InputError(f"camera {job.camera!r} preset {job.preset!r} is listed twice ({seen[job.key]} and "
                             f"{job.where}): one job per camera and preset")
        seen[job.key] = job.where
    return jobs


def _is_yaml_list(text: str) -> bool:
    first = next((s.strip() for s in text.splitlines() if s.strip() and not s.strip().startswith("#")), "")
    return first.startswith(("-", "[", "---")) or looks_structured(text)


def _csv_rows(text: str, source: str) -> list[tuple[str, dict]]:
    reader = csv.reader(io.StringIO(text))
    lines = [(reader.line_num, row) for row in reader if any(c.strip() for c in row)]
    if not lines:
        raise InputError("the manifest is empty", source=source)
    header = [c.strip() for c in lines[0][1]]
    _check_columns(header, source, lines[0][0])
    out = []
    for num, row in lines[1:]:
        if len(row) != len(header):
            raise InputError(f"expected {len(header)} cells ({','.join(header)}), got {len(row)}", source=source,
                             line=num)
        out.append((f"{source}:{num}", dict(zip(header, (c.strip() for c in row), strict=True))))
    return out


def _yaml_rows(text: str, source: str) -> list[tuple[str, dict]]:
    from .text import SafeUniqueLoader, load_yaml

    data = load_yaml(text, SafeUniqueLoader, source)
    if isinstance(data, dict) and set(data) == {"jobs"}:
        data = data["jobs"]
    if not isinstance(data, list):
        raise InputError(f"expected a list of jobs (camera, preset, reference, current), got {type(data).__name__}",
                         source=source)
    out = []
    for k, entry in enumerate(data):
        where = f"{source}: job {k + 1}"
        if not isinstance(entry, dict):
            raise InputError(f"job {k + 1}: expected a mapping, got {type(entry).__name__}", source=source)
        _check_columns([str(c) for c in entry], source, None, where=f"job {k + 1}: ")
        out.append((where, {str(c): ("" if v is None else str(v)) for c, v in entry.items()}))
    return out


def _check_columns(names: list[str], source: str, line: int | None, where: str = "") -> None:
    known = MANIFEST_COLUMNS + MANIFEST_OPTIONAL
    unknown = [c for c in names if c not in known]
    if unknown:
        raise InputError(f"{where}unknown column {unknown[0]!r} (a manifest has {', '.join(MANIFEST_COLUMNS)} and "
                         f"optionally {', '.join(MANIFEST_OPTIONAL)})", source=source, line=line)
    missing = [c for c in MANIFEST_COLUMNS if c not in names]
    if missing:
        raise InputError(f"{where}missing column {missing[0]!r} (a manifest has {', '.join(MANIFEST_COLUMNS)})",
                         source=source, line=line)
    if len(set(names)) != len(names):
        raise InputError(f"{where}a column is named twice", source=source, line=line)


def _job(row: dict, where: str, folder: str) -> FleetJob:
    for c in MANIFEST_COLUMNS:
        if not row[c]:
            raise InputError(f"{where}: empty {c!r}")
    zoom = _number(row, "zoom", where)
    if zoom is not None and not row.get("model"):
        raise InputError(f"{where}: a zoom reading needs a model (the model file's zoom table gives the intrinsics "
                         "at that zoom)")
    tilt = _number(row, "preset_tilt_deg", where)
    if tilt is not None and not -90 <= tilt <= 90:
        raise InputError(f"{where}: preset_tilt_deg must be within [-90, 90] degrees, got {tilt:g}")
    model = _resolve(row["model"], folder) if row.get("model") else None
    return FleetJob(row["camera"], row["preset"], _resolve(row["reference"], folder),
                    _resolve(row["current"], folder), model, zoom, tilt or 0.0, where)


def _number(row: dict, column: str, where: str) -> float | None:
    if not row.get(column):
        return None
    try:
        value = float(row[column])
    except ValueError:
        raise InputError(f"{where}: {column} must be a number, got {row[column]!r}") from None
    if not math.isfinite(value):
        raise InputError(f"{where}: {column} must be finite, got {row[column]!r}")
    return value


# ------------------------------------------------------------------------------------------------ report
class ReportWriter:
    """Append report rows to a CSV file, one complete line at a time, flushed to disk as each arrives.

    A new report gets the header; ``resume=True`` continues an existing one (its header must be
    :data:`REPORT_COLUMNS`). Without ``resume`` an existing report is refused, so that last night's
    report is never lost to a new run.
    """

    def __init__(self, path, resume: bool = False):
        from .atomic import check_writable

        self.path = str(path)
        check_writable(self.path, edits=self.path if resume else None)  # --resume edits its report in place
        exists = os.path.exists(self.path) and os.path.getsize(self.path) > 0
        if exists and not resume:
            raise InputError(f"the report {self.path} exists: --resume to continue it, or write another file")
        if exists:
            _drop_cut_line(self.path)
        try:
            self._fh = open(self.path, "a", encoding="utf-8", newline="")
        except OSError as exc:
            raise InputError(f"cannot write {self.path}: {exc.strerror}") from None
        self._writer = csv.writer(self._fh, lineterminator="\n")
        if not exists:
            self._write(REPORT_COLUMNS)

    def write(self, row: dict) -> None:
        self._write([_cell(row.get(c)) for c in REPORT_COLUMNS])

    def _write(self, cells) -> None:
        try:
            self._writer.writerow(cells)
            self._fh.flush()
            os.fsync(self._fh.fileno())
        except OSError as exc:
            raise InputError(f"cannot write {self.path}: {exc.strerror}") from None

    def close(self) -> None:
        self._fh.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    return " ".join(str(v).split())  # one line per row, whatever the message


def _drop_cut_line(path: str) -> None:
    """Remove a last line without its newline (a run killed while writing it)."""
    with open(path, "rb+") as fh:
        data = fh.read()
        if data and not data.endswith(b"\n"):
            fh.truncate(data.rfind(b"\n") + 1)


def read_report(path) -> list[dict]:
    """Rows of a report (values as strings, numbers converted: floats, ``inliers`` int, empty -> None)."""
    text = read_text(path)
    source = source_name(path)
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]  # a line cut short by a crash
    reader = csv.reader(io.StringIO(text))
    rows = list(reader)
    if not rows or tuple(c.strip() for c in rows[0]) != REPORT_COLUMNS:
        raise InputError(f"not a ptzcal fleet report (the header must be {','.join(REPORT_COLUMNS)})", source=source,
                         line=1)
    return [_report_row(r, source, k + 2) for k, r in enumerate(rows[1:]) if r]


_THRESHOLD_IN_MESSAGE = re.compile(r"(?<!zoom )\bthreshold (\S+) deg\b")
_ZOOM_THRESHOLD_IN_MESSAGE = re.compile(r"\bzoom threshold (\S+) %")


def check_report_threshold(rows: list[dict], threshold_deg: float, source: str,
                           zoom_threshold_percent: float | None = None) -> None:
    """Refuse to resume a report whose ok/drifted rows were judged with another threshold (their message says
    ``drift X deg <= threshold T deg`` and ``... <= zoom threshold Z %``): the report would mix two thresholds
    without a word."""
    checks = [(_THRESHOLD_IN_MESSAGE, f"{threshold_deg:g}", "--threshold")]
    if zoom_threshold_percent is not None:
        checks.append((_ZOOM_THRESHOLD_IN_MESSAGE, f"{zoom_threshold_percent:g}", "--zoom-threshold"))
    for k, row in enumerate(rows):
        if row["status"] == "failed":
            continue
        for pattern, want, option in checks:
            m = pattern.search(row.get("message") or "")
            if m and m.group(1) != want:
                raise InputError(f"its rows were judged with {option} {m.group(1)}, this run has {option} {want}: "
                                 "resume with the same threshold (or start a new report)", source=source, line=k + 2)


def _report_row(cells: list[str], source: str, line: int) -> dict:
    if len(cells) != len(REPORT_COLUMNS):
        raise InputError(f"expected {len(REPORT_COLUMNS)} cells, got {len(cells)}", source=source, line=line)
    row: dict = dict(zip(REPORT_COLUMNS, cells, strict=True))
    if row["status"] not in STATUSES:
        raise InputError(f"status must be one of {', '.join(STATUSES)}, got {row['status']!r}", source=source,
                         line=line)
    for c in ("pan_deg", "tilt_deg", "zoom_ratio", "pan_se_deg", "tilt_se_deg", "coverage", "inliers"):
        if row[c] == "":
            row[c] = None
            continue
        try:
            row[c] = int(row[c]) if c == "inliers" else float(row[c])
        except ValueError:
            raise InputError(f"column {c!r}: not a number: {row[c]!r}", source=source, line=line) from None
        if not math.isfinite(row[c]):
            raise InputError(f"column {c!r}: not a finite number: {cells[REPORT_COLUMNS.index(c)]!r}", source=source,
                             line=line)
    row["message"] = row["message"] or None
    return row


# ------------------------------------------------------------------------------------- synthetic fleets
def write_synth_fleet(folder, fleet) -> dict:
    """Write a :class:`ptzcal.synth.fleet.SynthFleet` into ``folder`` (which must exist): ``camera.yaml``,
    the frames ``CAMERA_PRESET_reference.png`` / ``_current.png``, ``manifest.csv`` and ``truth.csv``.
    Returns the paths written (manifest, truth, camera)."""
    import cv2

    from .atomic import write_bytes, write_text
    from .camera_files import dumps_ptzcal
    from .output import dumps

    folder = str(folder)
    if not os.path.isdir(folder):
        raise InputError(f"folder {folder} does not exist")
    camera = os.path.join(folder, "camera.yaml")
    write_text(camera, dumps_ptzcal(fleet.intrinsics))
    rows = []
    for p in fleet.presets:  # a few images per camera: encoding dominates
        names = [f"{p.camera}_{p.preset}_{which}.png" for which in ("reference", "current")]
        for name, img in zip(names, (p.reference, p.current), strict=True):
            if img is None:  # "missing"
                continue
            ok, buf = cv2.imencode(".png", img)
            data = buf.tobytes()
            write_bytes(os.path.join(folder, name), data[: len(data) // 2] if p.broken == "corrupt" and
                        name == names[1] else data)
        rows.append({"camera": p.camera, "preset": p.preset, "reference": names[0], "current": names[1],
                     "model": "camera.yaml", "preset_tilt_deg": p.preset_tilt_deg})
    manifest, truth = os.path.join(folder, "manifest.csv"), os.path.join(folder, "truth.csv")
    write_text(manifest, dumps(rows, "csv"))
    write_text(truth, dumps(fleet.truth(), "csv"))
    return {"manifest": manifest, "truth": truth, "camera": camera}


__all__ = ["MANIFEST_COLUMNS", "MANIFEST_OPTIONAL", "REPORT_COLUMNS", "FleetJob", "ReportWriter", "absolute", "is_url",
           "read_manifest", "read_report", "write_synth_fleet"]
