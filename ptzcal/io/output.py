"""Writing results: YAML (default), JSON or CSV, to standard output or atomically to a file.

Results are plain mappings; numpy scalars and arrays are converted to Python numbers and lists
(matrices as lists of rows) so that YAML stays readable and safe-loadable.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import re
import sys

import numpy as np
import yaml

from .atomic import atomic_path

FORMATS = ("yaml", "json", "csv")


def to_builtin(obj):
    """Recursively convert numpy types (and tuples) to plain Python for YAML/JSON."""
    if isinstance(obj, dict):
        return {str(k): to_builtin(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_builtin(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_builtin(obj.tolist())
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    return obj


# libyaml's emitter when PyYAML was built with it (the same text, about 2.5x faster on long tables)
class _Dumper(getattr(yaml, "CSafeDumper", yaml.SafeDumper)):
    pass


def _repr_list(dumper, data):
    # short lists of numbers (matrix rows, vectors) in flow style: [1.0, 2.0, 3.0]
    flow = len(data) <= 12 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_Dumper.add_representer(list, _repr_list)


def dumps(result, fmt: str = "yaml", *, plain: bool = False) -> str:
    """Serialize ``result`` (a mapping, or for CSV a list of flat mappings) as text.

    ``fmt`` is ``yaml`` (short numeric lists in flow style), ``json`` or ``csv``; NaN/inf become null.

    >>> print(dumps({"pan_deg": np.float64(1.5), "row": np.array([1.0, 2.0])}), end="")
    pan_deg: 1.5
    row: [1.0, 2.0]
    >>> print(dumps([{"u": 1.0, "v": None}], "csv"), end="")
    u,v
    1.0,
    """
    data = result if plain else to_builtin(result)  # plain: already Python values (see dumps_columns)
    if fmt == "json":
        return json.dumps(data, indent=2) + "\n"
    if fmt == "csv":
        rows = data if isinstance(data, list) else [data]
        buf = io.StringIO()
        if rows:
            writer = csv.DictWriter(buf, fieldnames=list(rows[0].keys()), lineterminator="\n")
            writer.writeheader()
            for r in rows:
                writer.writerow({k: ("" if v is None else v) for k, v in r.items()})
        return buf.getvalue()
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=False, width=120)


def builtin_columns(columns: dict) -> dict[str, list]:
    """Named columns (arrays (N,)) as lists of Python values, converted a whole column at a time:
    floats (-0.0 as 0.0, NaN/inf as None), ints, bools.

    >>> builtin_columns({"u": np.array([1.5, np.nan, -0.0]), "ok": np.array([True, False, True])})
    {'u': [1.5, None, 0.0], 'ok': [True, False, True]}
    """
    out = {}
    for name, col in columns.items():  # a few columns, each converted by numpy
        a = np.asarray(col)
        if a.dtype.kind == "f":
            a = a + 0.0  # -0.0 -> 0.0 (no "tilt_deg: -0.0" for a pixel on the horizon line)
            bad = ~np.isfinite(a)
            if bad.any():
                a = a.astype(object)
                a[bad] = None
        out[str(name)] = a.tolist() if a.dtype != object else [to_builtin(v) for v in a.tolist()]
    return out


def dumps_columns(columns: dict, fmt: str = "yaml", extra: dict | None = None, single: bool = False) -> str:
    """Serialize named columns (arrays (N,)) as N rows (one mapping when ``single``), each with the scalars
    ``extra``; the same text as :func:`dumps` of the list of row mappings, without a conversion per value.

    >>> print(dumps_columns({"u": np.array([1.0, 2.0]), "in_view": np.array([True, False])}, "csv"), end="")
    u,in_view
    1.0,True
    2.0,False
    """
    return "".join(iter_columns(columns, fmt, extra, single))


#: rows converted and written at a time by :func:`iter_columns`
CHUNK_ROWS = 4096


def iter_columns(columns: dict, fmt: str = "yaml", extra: dict | None = None, single: bool = False,
                 chunk_rows: int = CHUNK_ROWS):
    """The text of :func:`dumps_columns` in pieces of ``chunk_rows`` rows (CSV, and YAML of plain columns),
    so that a large table is written while it is converted: memory a few chunks, not the whole text and a
    Python object per value. JSON and the other YAML tables come as one piece."""
    extra = to_builtin(dict(extra or {}))
    if single and fmt != "csv":  # one mapping: it lists the command's warnings, as emit's results do
        extra = with_warnings(extra)
    n = len(next(iter(columns.values()))) if columns else 0
    chunks = (builtin_columns({k: np.asarray(c)[lo:lo + chunk_rows] for k, c in columns.items()})
              for lo in range(0, max(n, 1), chunk_rows))
    if fmt == "csv":
        yield from _csv_rows(chunks, list(columns), extra, single)
        return
    if fmt == "yaml" and not single and _yaml_rows_apply(columns, extra):
        yield from _yaml_rows(chunks, extra, n)
        return
    cols = builtin_columns(columns)
    keys = list(cols)
    # a fresh copy of the scalars in each row: a list shared by all rows would be written as YAML aliases
    rows = [dict(zip(keys, vals, strict=True), **to_builtin(extra)) for vals in zip(*cols.values(), strict=True)]
    yield dumps(rows[0] if single else rows, fmt, plain=True)


def _csv_rows(chunks, names: list[str], extra: dict, single: bool):
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")  # None is written as an empty cell
    writer.writerow([*names, *extra])
    for cols in chunks:
        m = len(next(iter(cols.values()))) if cols else 0
        rows = zip(*cols.values(), *(itertools.repeat(v, m) for v in extra.values()), strict=True)
        writer.writerows(itertools.islice(rows, 1) if single else rows)
        yield buf.getvalue()
        buf.seek(0)
        buf.truncate()
        if single:
            return


_PLAIN_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
# plain words that YAML 1.1 reads as something else than a string key
_RESERVED = {"y", "n", "yes", "no", "on", "off", "true", "false", "null"}


def _yaml_scalar(v) -> str:
    """A float, int, bool or None as PyYAML's SafeRepresenter writes it."""
    if v is None:
        return "null"
    if v is True or v is False:
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    text = repr(float(v)).lower()  # finite: builtin_columns made the others None
    return text.replace("e", ".0e", 1) if "." not in text and "e" in text else text


def _yaml_rows_apply(columns: dict, extra: dict) -> bool:
    """Whether :func:`_yaml_rows` reproduces PyYAML's text for these columns and scalars exactly: plain keys,
    numeric or bool columns, no long string (PyYAML may fold it at another column inside a list item)."""
    keys = [*columns, *extra]
    if not columns or any(not _PLAIN_KEY.fullmatch(str(k)) or str(k).lower() in _RESERVED for k in keys):
        return False
    if any(isinstance(v, str) and len(v) > 60 for v in extra.values()):
        return False
    return all(np.asarray(c).dtype.kind in "biuf" for c in columns.values())


def _yaml_rows(chunks, extra: dict, n: int):
    """The YAML of the list of row mappings (the text :func:`dumps` gives), a chunk of rows at a time,
    without PyYAML's node graph (which cost about 4 KB and 0.1 ms per row)."""
    if n == 0:
        yield "[]\n"
        return
    tail = ""
    if extra:  # the same scalars in every row: written once by PyYAML, indented as in a list item
        tail = "".join("  " + ln + "\n" for ln in dumps(extra, plain=True).splitlines())
    for cols in chunks:
        names = list(cols)
        prefixes = [f"- {names[0]}: ", *(f"  {k}: " for k in names[1:])]
        columns = [[_yaml_scalar(v) for v in col] for col in cols.values()]
        out = []
        for vals in zip(*columns, strict=True):
            out.extend(p + v + "\n" for p, v in zip(prefixes, vals, strict=True))
            if tail:
                out.append(tail)
        yield "".join(out)


def emit_text(text, output: str | None = None, *, edits=None) -> None:
    """Write ``text`` (a str, or an iterable of str pieces written as they come, e.g. :func:`iter_columns`)
    to ``output`` atomically, or to standard output when ``output`` is None/``-`` (the one home of "stdout
    or a file"); ``edits``: the input file this write may replace (edited in place)."""
    pieces = [text] if isinstance(text, str) else text
    if output in (None, "-"):
        for piece in pieces:
            write_stdout(piece)
        return
    with atomic_path(output, edits=edits) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        for piece in pieces:
            fh.write(piece)


def write_stdout(text: str) -> None:
    """Write ``text`` to standard output and flush it; a closed stream, a full disk (``> /dev/full``) or
    the file size limit is an InputError "cannot write to standard output: ..." (a reader that went away,
    BrokenPipeError, is left to the CLI: it ends quietly)."""
    from ..errors import InputError

    try:
        sys.stdout.write(text)
        sys.stdout.flush()
    except BrokenPipeError:
        raise
    except (OSError, ValueError, AttributeError) as exc:
        reason = getattr(exc, "strerror", None) or ("it is closed" if sys.stdout is None else str(exc))
        raise InputError(f"cannot write to standard output: {reason}") from None


def with_warnings(result):
    """``result`` (a mapping) with the warnings the running command gave so far appended to its ``warnings``
    list (each once); other results, and a command without warnings, unchanged."""
    from .atomic import session_warnings

    said = session_warnings()
    if not said or not isinstance(result, dict):
        return result
    have = list(result.get("warnings") or [])
    return {**result, "warnings": have + [w for w in said if w not in have]}


def emit(result, output: str | None = None, fmt: str = "yaml") -> None:
    """Write ``result`` to ``output`` atomically, or to standard output when ``output`` is None/``-``;
    a mapping gets the command's warnings in its ``warnings`` list (:func:`with_warnings`)."""
    emit_text(dumps(with_warnings(result), fmt), output)
