"""Reading text inputs: a path or ``-`` for standard input, numeric tables, YAML/JSON mappings.

Numeric tables: rows of numbers separated by whitespace and/or commas, ``#`` comments, blank
lines ignored, and an optional (non-numeric) header line before the first data row.

YAML is read with safe loading only (a ``yaml.SafeLoader`` that also refuses a key given twice; JSON is
a subset). OpenCV's FileStorage YAML (``%YAML:1.0`` header, ``!!opencv-matrix`` tags) is handled in
:mod:`ptzcal.io.camera_files`.
"""

from __future__ import annotations

import io
import re
import sys
import warnings

import numpy as np
import yaml

from ..errors import InputError

STDIN = "-"
_SPLIT = re.compile(r"[\s,;]+")
_TO_SPACE = str.maketrans(",;", "  ")


class _SafeUniqueLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a key given twice in one mapping (PyYAML keeps the last silently:
    a hand-edited file with two ``fx:`` would use the second without a word)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                    seen.add(key)
                except TypeError:  # an unhashable key: SafeLoader reports it
                    continue
                if duplicate:
                    raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
        return super().construct_mapping(node, deep=deep)


def source_name(path) -> str:
    """How a path is named in messages: the path itself, or ``<stdin>``."""
    return "<stdin>" if str(path) == STDIN else str(path)


def read_text(path) -> str:
    """Return the text of ``path`` (``-`` reads standard input); InputError when it cannot be read.

    UTF-8, with a leading byte-order mark (as Windows tools write) dropped, so that it is not taken for
    a header cell; bytes that are not UTF-8 (an image, a binary file) are refused, also on stdin.
    """
    if str(path) == STDIN:
        raw = getattr(sys.stdin, "buffer", None)
        if raw is None:  # a text stream without bytes underneath (tests, embedding)
            return sys.stdin.read().removeprefix("\ufeff")
        try:
            return raw.read().decode("utf-8-sig")
        except UnicodeDecodeError:
            raise InputError("not a text file (cannot decode as UTF-8)", source=source_name(path)) from None
    try:
        with open(path, encoding="utf-8-sig") as fh:
            return fh.read()
    except FileNotFoundError:
        raise InputError("file not found", source=str(path)) from None
    except IsADirectoryError:
        raise InputError("is a folder, not a file", source=str(path)) from None
    except UnicodeDecodeError:
        raise InputError("not a text file (cannot decode as UTF-8)", source=str(path)) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", source=str(path)) from None


def looks_structured(text: str) -> bool:
    """True when ``text`` is a YAML/JSON mapping rather than a plain numeric table."""
    for line in text.splitlines():
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        if s.startswith(("{", "%YAML", "---")):
            return True
        return bool(re.match(r"^[A-Za-z_][\w\-]*\s*:", s))
    return False


def parse_table(text: str, ncols: int | tuple[int, ...] | None, source: str) -> np.ndarray:
    """Parse a numeric table; every row must have ``ncols`` columns (one of them if a tuple).

    Returns float64 (N, ncols). A single line of words before the data (no cell a number) is a header.

    >>> parse_table("u v\\n1, 2\\n3 4  # a comment\\n", 2, "pixels.txt").tolist()
    [[1.0, 2.0], [3.0, 4.0]]

    Raises InputError naming the file and line for ragged rows or non-numeric cells.
    """
    allowed = (ncols,) if isinstance(ncols, int) else ncols
    fast = _fast_table(text, allowed)
    if fast is not None:
        return fast
    # the validating pass (also for the messages: which line, which cell)
    rows: list[list[float]] = []
    width = None
    seen_data = False
    header_skipped = False
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        cells = [c for c in _SPLIT.split(line) if c]
        try:
            vals = [float(c) for c in cells]
        except ValueError:
            # a header has no number in it: "1 2a" is a broken first row, not a header to drop silently
            if not seen_data and not header_skipped and not any(_is_float(c) for c in cells):
                header_skipped = True
                continue
            bad = next(c for c in cells if not _is_float(c))
            raise InputError(f"not a number: {bad!r}", source=source, line=lineno) from None
        seen_data = True
        if width is None:
            width = len(vals)
            if allowed is not None and width not in allowed:
                want = " or ".join(str(a) for a in allowed)
                raise InputError(f"expected {want} columns, got {width}", source=source, line=lineno)
        elif len(vals) != width:
            raise InputError(f"expected {width} columns like the first row, got {len(vals)}",
                             source=source, line=lineno)
        rows.append(vals)
    if not rows:
        raise InputError("no numeric rows found", source=source)
    return np.asarray(rows, dtype=np.float64)


def _fast_table(text: str, allowed) -> np.ndarray | None:
    """The table parsed by numpy's C reader (``np.loadtxt``) when it is well formed, else None.

    About 8x faster than the validating loop of :func:`parse_table` on 10^6 rows; any file it does
    not take as is (ragged rows, non-numeric cells, a wrong column count, no rows) goes through that
    loop, which gives the message with the line number.
    """
    start = 0
    for raw in text.splitlines(keepends=True):  # up to the first data line (a header is skipped)
        line = raw.split("#", 1)[0].strip()
        if line:
            cells = [c for c in _SPLIT.split(line) if c]
            if not any(_is_float(c) for c in cells):  # a header (no number in it): skipped
                start += len(raw)
            break
        start += len(raw)
    body = text[start:].translate(_TO_SPACE)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # loadtxt only warns on an empty input
            arr = np.loadtxt(io.StringIO(body), dtype=np.float64, comments="#", ndmin=2)
    except (ValueError, UserWarning):
        return None
    if arr.size == 0 or (allowed is not None and arr.shape[1] not in allowed):
        return None
    return arr


def _is_float(c: str) -> bool:
    try:
        float(c)
    except ValueError:
        return False
    return True


def read_table(path, ncols: int | tuple[int, ...] | None = None) -> np.ndarray:
    """Read a numeric table from ``path`` (or ``-``); see :func:`parse_table`."""
    return parse_table(read_text(path), ncols, source_name(path))


def parse_mapping(text: str, source: str) -> dict:
    """Parse YAML or JSON text into a mapping (safe loading, duplicate keys refused); InputError otherwise."""
    if text.lstrip().startswith("%YAML") or "!!opencv-matrix" in text:  # OpenCV 4 writes %YAML:1.0, 5 %YAML 1.2
        from .camera_files import parse_opencv_yaml

        return parse_opencv_yaml(text, source)
    try:
        data = yaml.load(text, Loader=_SafeUniqueLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        problem = getattr(exc, "problem", None) or "invalid YAML"
        raise InputError(f"cannot parse YAML/JSON: {problem}", source=source, line=line) from None
    if not isinstance(data, dict):
        raise InputError(f"expected a YAML/JSON mapping, got {type(data).__name__}", source=source)
    return data


def read_mapping(path) -> dict:
    """Read a YAML/JSON mapping from ``path`` (or ``-``) with safe loading."""
    return parse_mapping(read_text(path), source_name(path))


def get_array(mapping: dict, key: str, shape: tuple, source: str) -> np.ndarray:
    """``mapping[key]`` as a finite float array of ``shape`` (-1 for any length); InputError naming the key."""
    if key not in mapping:
        raise InputError("missing key", source=source, key=key)
    try:
        arr = np.asarray(mapping[key], dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError("must hold numbers only", source=source, key=key) from None
    ok = arr.ndim == len(shape) and all(w in (-1, s) for w, s in zip(shape, arr.shape, strict=False))
    if not ok:
        want = "(" + ", ".join("N" if w == -1 else str(w) for w in shape) + ")"
        raise InputError(f"must have shape {want}, got {tuple(arr.shape)}", source=source, key=key)
    if not np.all(np.isfinite(arr)):
        raise InputError("holds a non-finite value", source=source, key=key)
    return arr
