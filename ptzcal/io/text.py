"""Reading text inputs: a path or ``-`` for standard input, numeric tables, YAML/JSON mappings.

Numeric tables: rows of numbers separated by whitespace and/or commas, ``#`` comments, blank
lines ignored, and an optional (non-numeric) header line before the first data row.

YAML is read with safe loading only (a ``yaml.SafeLoader`` that also refuses a key given twice; JSON is
a subset, read by the json module when the text is JSON). OpenCV's FileStorage YAML (``%YAML:1.0`` header,
``!!opencv-matrix`` tags) is read by :func:`parse_opencv_yaml` (what a camera file means is
:mod:`ptzcal.io.camera_files`). Numbers are read as a person means them (:data:`YAML_NUMBERS`), not as YAML 1.1's
octal and base 60.

Limits (so that a hostile or broken file is an error, not an exhausted machine): a YAML/JSON document
of more than :data:`MAX_YAML_BYTES` is refused before parsing; aliases may not expand the document to
more than twice its own node count plus :data:`MAX_ALIAS_NODES` nodes (the "billion laughs" file is
refused, a few ``<<: *defaults`` merges are fine); recursive aliases and nesting deeper than Python's
recursion limit are refused; a text input file larger than :data:`MAX_TEXT_BYTES` is refused unread.
"""

from __future__ import annotations

import json
import os
import re
import sys
import warnings

import numpy as np
import yaml

from ..errors import InputError

STDIN = "-"

#: a YAML/JSON document larger than this (in bytes) is refused before parsing
MAX_YAML_BYTES = 64 * 1024 * 1024
#: aliases may add at most this many nodes beyond twice the document's own node count
MAX_ALIAS_NODES = 100_000
#: a text input (points, matrices, YAML) larger than this is refused before it is read
MAX_TEXT_BYTES = 2 * 1024**3
_SPLIT = re.compile(r"[\s,;]+")
_TO_SPACE = str.maketrans(",;", "  ")
# line breaks of str.splitlines that np.loadtxt reads differently: \v, \f, ... within a line, and a lone \r (old Mac
# files) ends a line for it but not a "#" comment, which swallowed the rows after it
_ODD_BREAKS = re.compile("[\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029]|\r(?!\n)")


class SafeUniqueLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a key given twice in one mapping (PyYAML keeps the last silently:
    a hand-edited file with two ``fx:`` would use the second without a word), and reads numbers as a person
    means them (:data:`YAML_NUMBERS`): ``0400`` is 400, not YAML 1.1's octal 256; ``13:20`` is the text
    "13:20", not YAML 1.1's base-60 800 (so a reader refuses it as not a number); ``1e5`` is 100000.0.

    >>> yaml.load("{a: 0400, b: 13:20, c: 1e5, d: 1_000, e: 0x10}", SafeUniqueLoader)
    {'a': 400, 'b': '13:20', 'c': 100000.0, 'd': 1000, 'e': 16}
    """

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


#: how YAML numbers are read (every YAML read of ptzcal goes through :class:`SafeUniqueLoader`): plain decimal
#: integers (a leading zero is decimal: ``0400`` = 400), ``0x``/``0b`` integers, ``_`` between digits (``1_000``),
#: decimal floats with a dot and/or an exponent (``1.5``, ``1.``, ``.5``, ``1e5``, ``1.0e+5``), ``.inf``/``.nan``
#: (refused later by every reader that needs a finite value). YAML 1.1's base 60 (``13:20``, ``1:30.5``) is not a
#: number: it stays text, and a reader expecting a number refuses it naming the key.
YAML_NUMBERS = {
    "int": re.compile(r"^[-+]?(?:0b[01_]+|0x[0-9a-fA-F_]+|[0-9][0-9_]*)$"),
    "float": re.compile(r"^[-+]?(?:(?:[0-9][0-9_]*\.[0-9_]*|\.[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)?"
                        r"|[0-9][0-9_]*[eE][-+]?[0-9]+|\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
}
_NUMBER_TAGS = {"int": "tag:yaml.org,2002:int", "float": "tag:yaml.org,2002:float"}


def _construct_int(loader, node) -> int:
    """A YAML integer read as a person means it: decimal (leading zeros too), or 0x.. / 0b.. when so written."""
    text = loader.construct_scalar(node).replace("_", "")
    sign = -1 if text.startswith("-") else 1
    digits = text.lstrip("+-")
    if digits[:2] in ("0x", "0b"):
        return sign * int(digits[2:], 16 if digits[1] == "x" else 2)
    return sign * int(digits, 10)  # ValueError (e.g. "!!int 13:20") becomes the loader's InputError


def _construct_float(loader, node) -> float:
    """A YAML float: decimal, ``.inf``, ``.nan``; base 60 is refused (ValueError -> the loader's InputError)."""
    text = loader.construct_scalar(node).replace("_", "").lower()
    sign = -1.0 if text.startswith("-") else 1.0
    body = text.lstrip("+-")
    if body == ".inf":
        return sign * float("inf")
    if body == ".nan":
        return float("nan")
    return sign * float(body)


def _install_number_rules(loader_cls) -> None:
    resolvers = {first: [(tag, rx) for tag, rx in rules if tag not in _NUMBER_TAGS.values()]
                 for first, rules in loader_cls.yaml_implicit_resolvers.items()}
    loader_cls.yaml_implicit_resolvers = resolvers
    for kind in ("int", "float"):  # int first: a plain integer is never a float
        loader_cls.add_implicit_resolver(_NUMBER_TAGS[kind], YAML_NUMBERS[kind], list("-+0123456789."))
    loader_cls.add_constructor(_NUMBER_TAGS["int"], _construct_int)
    loader_cls.add_constructor(_NUMBER_TAGS["float"], _construct_float)


_install_number_rules(SafeUniqueLoader)


class OpenCVLoader(SafeUniqueLoader):
    """:class:`SafeUniqueLoader` that understands OpenCV FileStorage's ``!!opencv-matrix`` (rows, cols, dt, data;
    ``dt: 2f`` is a 2-channel matrix, read as (rows, cols, 2)) and ``!!opencv-nd-matrix`` (sizes, dt, data) as
    float arrays."""


def _construct_opencv_matrix(loader, node):
    m, data, channels = _matrix_fields(loader, node)
    rows, cols = count_value(m.get("rows")), count_value(m.get("cols"))
    if rows is None or cols is None or data is None or channels is None:
        _refuse(node, "opencv-matrix needs rows and cols (integers >= 0), dt (e.g. d, f, 2f) and data (finite "
                "numbers)")
    if data.size != rows * cols * channels:
        each = f" of {channels} channels" if channels > 1 else ""
        _refuse(node, f"opencv-matrix has {data.size} values for {rows}x{cols}{each}")
    return data.reshape((rows, cols, channels) if channels > 1 else (rows, cols))


def _matrix_fields(loader, node):
    """``(mapping, data or None, channels or None)`` of an OpenCV matrix node."""
    m = loader.construct_mapping(node, deep=True)
    try:
        data = get_array(m, "data", None, "")
    except InputError:
        data = None
    return m, data, _channels(m.get("dt", "d"))


def _refuse(node, message: str):
    raise yaml.constructor.ConstructorError(None, None, message, node.start_mark)


def _channels(dt) -> int | None:
    """The channel count of an OpenCV ``dt`` (``d`` 1, ``2f`` 2, ``3d`` 3; OpenCV's types u c w s i f d h), or None."""
    match = re.fullmatch(r"([1-9][0-9]?)?([ucwsifdh])", dt) if isinstance(dt, str) else None
    return int(match.group(1) or 1) if match else None


def integer_value(v) -> int | None:
    """``v`` as an int when it is an integer (3.0 is 3; not True, not 3.5, not inf), else None."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or (isinstance(v, float) and not v.is_integer()):
        return None
    return int(v)


def count_value(v) -> int | None:
    """``v`` as a matrix dimension (an integer >= 0), or None."""
    n = integer_value(v)
    return n if n is not None and n >= 0 else None


def _construct_opencv_nd_matrix(loader, node):
    """``!!opencv-nd-matrix`` (sizes, dt, data), as cv2.FileStorage writes 1-D and n-D arrays."""
    m, data, channels = _matrix_fields(loader, node)
    sizes = m.get("sizes")
    dims = [count_value(v) for v in sizes] if isinstance(sizes, list) and sizes else None
    if dims is None or None in dims or channels is None or data is None:
        _refuse(node, "opencv-nd-matrix needs sizes (integers >= 0), dt and data (finite numbers)")
    shape = (*dims, channels) if channels > 1 else tuple(dims)
    if data.size != int(np.prod(shape)):
        _refuse(node, f"opencv-nd-matrix has {data.size} values for sizes {dims}")
    return data.reshape(shape)


OpenCVLoader.add_constructor("tag:yaml.org,2002:opencv-matrix", _construct_opencv_matrix)
OpenCVLoader.add_constructor("tag:yaml.org,2002:opencv-nd-matrix", _construct_opencv_nd_matrix)


def parse_opencv_yaml(text: str, source: str) -> dict:
    """Parse OpenCV FileStorage YAML text (``%YAML:1.0`` or ``%YAML 1.2`` header) into a mapping (matrices as float
    arrays), with :class:`OpenCVLoader`."""
    check_yaml_size(text, source)
    body = re.sub(r"^%YAML[:\s]1\.\d+[^\n]*\n", "", text.lstrip(), count=1)
    data = load_yaml(body, OpenCVLoader, source, what="OpenCV YAML", lines_before=1)  # the header line
    if not isinstance(data, dict):
        raise InputError("expected an OpenCV FileStorage mapping", source=source)
    return data


def source_name(path) -> str:
    """How a path is named in messages: the path itself, or ``<stdin>``."""
    return "<stdin>" if str(path) == STDIN else str(path)


def read_text(path) -> str:
    """Return the text of ``path`` (``-`` reads standard input); InputError when it cannot be read.

    UTF-8, with a leading byte-order mark (as Windows tools write) dropped, so that it is not taken for
    a header cell; bytes that are not UTF-8 (an image, a binary file) are refused, also on stdin.
    """
    from .atomic import register_input

    if str(path) == STDIN:
        register_input(path)  # standard input may be a file too (`< rig.txt`): never an output then
        try:
            raw = getattr(sys.stdin, "buffer", None)
            if raw is None:  # a text stream without bytes underneath (tests, embedding)
                return sys.stdin.read().removeprefix("\ufeff")
            return _read_stream(raw, source_name(path))
        except OSError as exc:
            raise InputError(f"cannot read: {exc.strerror or exc}", source=source_name(path)) from None
    try:
        register_input(path, hold=True)
        size = os.stat(path).st_size
        if size > MAX_TEXT_BYTES:
            raise InputError(f"file is {_size(size)}, larger than the {_size(MAX_TEXT_BYTES)} limit for a text input",
                             source=str(path))
        with open(path, "rb") as fh:
            return _read_stream(fh, str(path))
    except FileNotFoundError:
        raise InputError("file not found", source=str(path)) from None
    except IsADirectoryError:
        raise InputError("is a folder, not a file", source=str(path)) from None
    except UnicodeDecodeError:
        raise InputError("not a text file (cannot decode as UTF-8)", source=str(path)) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", source=str(path)) from None


#: a stream is read this many bytes at a time
_CHUNK_BYTES = 1 << 20


def _read_stream(fh, source: str) -> str:
    """The UTF-8 text of the binary stream ``fh`` (a file, a pipe, a device), read in chunks with a running
    count: more than :data:`MAX_TEXT_BYTES` is refused when the count passes it, bytes that are not UTF-8 or
    a NUL byte (``/dev/zero``, a binary file) at the first chunk holding them, so that neither a device
    whose size says 0 nor an endless pipe is read into memory to its end."""
    import codecs

    decoder = codecs.getincrementaldecoder("utf-8-sig")()
    parts: list[str] = []
    total = 0
    while True:
        chunk = fh.read(_CHUNK_BYTES)
        if not chunk:
            break
        total += len(chunk)
        if total > MAX_TEXT_BYTES:
            raise InputError(f"input is larger than the {_size(MAX_TEXT_BYTES)} limit for a text input", source=source)
        try:
            parts.append(decoder.decode(chunk))
        except UnicodeDecodeError:
            raise InputError("not a text file (cannot decode as UTF-8)", source=source) from None
        if b"\0" in chunk:
            raise InputError("not a text file (holds a NUL byte)", source=source)
    try:
        parts.append(decoder.decode(b"", final=True))
    except UnicodeDecodeError:
        raise InputError("not a text file (cannot decode as UTF-8)", source=source) from None
    return "".join(parts)


def _size(n: int) -> str:
    """A byte count for messages: ``64 MiB``."""
    for unit, scale in (("GiB", 1024**3), ("MiB", 1024**2), ("KiB", 1024)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n} bytes"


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


def parse_table(text: str, ncols: int | tuple[int, ...] | None, source: str, finite: bool = False) -> np.ndarray:
    """Parse a numeric table; every row must have ``ncols`` columns (one of them if a tuple).

    Returns float64 (N, ncols). A single line of words before the data (no cell a number) is a header.
    Cells are what Python's ``float`` reads (``nan``, ``inf``, ``1e309`` = inf included); with ``finite=True`` a
    cell that is not a finite float64 is an InputError naming its line (callers that check finiteness
    themselves, with their own message, leave it False).

    >>> parse_table("u v\\n1, 2\\n3 4  # a comment\\n", 2, "pixels.txt").tolist()
    [[1.0, 2.0], [3.0, 4.0]]

    Raises InputError naming the file and line for ragged rows or non-numeric cells.
    """
    allowed = (ncols,) if isinstance(ncols, int) else ncols
    fast = _fast_table(text, allowed)
    if fast is not None and (not finite or np.isfinite(fast).all()):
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
        cap = width if width is not None else (max(allowed) if allowed is not None else None)
        cells, count = _split_cells(line, cap)
        if count is not None:  # more cells than any allowed width: say so without splitting the whole line
            if not seen_data and not header_skipped and not _any_number(line):
                header_skipped = True  # a (long) header
                continue
            want = f"{width} columns like the first row" if width is not None else \
                " or ".join(str(a) for a in allowed) + " columns"
            raise InputError(f"expected {want}, got {count}", source=source, line=lineno)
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
        if finite and not np.isfinite(vals).all():
            bad = cells[int(np.argmin(np.isfinite(vals)))]
            raise InputError(f"expected finite numbers, got a non-finite value {bad!r}", source=source, line=lineno)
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


_CELL = re.compile(r"[^\s,;]+")


def _any_number(line: str) -> bool:
    """Whether a cell of ``line`` is a number, looking at one cell at a time (no list of every cell)."""
    return any(_is_float(m.group()) for m in _CELL.finditer(line))


def _split_cells(line: str, cap: int | None) -> tuple[list[str], int | None]:
    """The cells of a stripped line, and None; or, when it has more than ``cap`` cells, its first ``cap``
    cells and the true count (counted without making a string per cell: one 40 MB line of numbers would
    be millions of them)."""
    if cap is None:
        return [c for c in _SPLIT.split(line) if c], None
    parts = _SPLIT.split(line, maxsplit=cap)
    if len(parts) <= cap:
        return [c for c in parts if c], None
    count = 1 + sum(1 for _ in _SPLIT.finditer(line))
    return parts[:cap], count


def _fast_table(text: str, allowed) -> np.ndarray | None:
    """The table parsed by numpy's C reader (``np.loadtxt``) when it is well formed, else None.

    About 8x faster than the validating loop of :func:`parse_table` on 10^6 rows; any file it does
    not take as is (ragged rows, non-numeric cells, a wrong column count, no rows) goes through that
    loop, which gives the message with the line number.
    """
    if _ODD_BREAKS.search(text):  # line breaks np.loadtxt reads otherwise than str.splitlines: the loop decides
        return None
    start = 0
    for raw in text.splitlines(keepends=True):  # up to the first data line (a header is skipped)
        line = raw.split("#", 1)[0].strip()
        if line:
            cells = [c for c in _SPLIT.split(line) if c]
            if not any(_is_float(c) for c in cells):  # a header (no number in it): skipped
                start += len(raw)
            break
        start += len(raw)
    if _has_long_line(text, _MAX_FAST_LINE):  # numpy's reader needs ~15 bytes per character of one line
        return None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # loadtxt only warns on an empty input
            lines = _lines(text, start, "," in text or ";" in text)
            arr = np.loadtxt(lines, dtype=np.float64, comments="#", ndmin=2)
    except (ValueError, UserWarning):
        return None
    if arr.size == 0 or (allowed is not None and arr.shape[1] not in allowed):
        return None
    return arr


def _lines(text: str, start: int, separators: bool):
    """The lines of ``text`` from offset ``start``, one at a time (numpy's reader takes them as they come:
    no copy of the whole text, where a StringIO held 4 bytes per character); commas and semicolons turned
    into spaces when ``separators``."""
    find, n = text.find, len(text)
    while start < n:
        end = find("\n", start)
        end = n if end < 0 else end
        line = text[start:end]
        yield line.translate(_TO_SPACE) if separators else line
        start = end + 1


#: a line longer than this (characters) is left to the validating loop, whose memory does not grow with it
_MAX_FAST_LINE = 4096


def _has_long_line(text: str, limit: int) -> bool:
    """True when a line of ``text`` is longer than ``limit`` characters; one ``rfind`` per ``limit``
    characters, not one step per line."""
    p, n = 0, len(text)
    while n - p > limit:
        nl = text.rfind("\n", p, p + limit + 1)
        if nl < 0:
            return True
        p = nl + 1
    return False


def _is_float(c: str) -> bool:
    try:
        float(c)
    except ValueError:
        return False
    return True


def read_table(path, ncols: int | tuple[int, ...] | None = None, finite: bool = False) -> np.ndarray:
    """Read a numeric table from ``path`` (or ``-``); see :func:`parse_table`."""
    return parse_table(read_text(path), ncols, source_name(path), finite=finite)


def parse_mapping(text: str, source: str) -> dict:
    """Parse YAML or JSON text into a mapping (safe loading, duplicate keys refused); InputError otherwise."""
    check_yaml_size(text, source)
    if text.lstrip().startswith("%YAML") or "!!opencv-matrix" in text:  # OpenCV 4 writes %YAML:1.0, 5 %YAML 1.2
        return parse_opencv_yaml(text, source)
    data = _json(text, source)
    if data is None:
        data = _load_yaml_fast(text, source)
    if not isinstance(data, dict):
        raise InputError(f"expected a YAML/JSON mapping, got {type(data).__name__}", source=source)
    return data


#: a top-level key line, and a row of numbers in YAML flow style (``- [0.5, 1e3, 42]``) as ptzcal and PyYAML write
#: point lists: only cells that :data:`YAML_NUMBERS` reads as plain decimal numbers (no ``_``, ``0x``, ``.inf``)
_TOP_KEY = re.compile(r"([A-Za-z_][A-Za-z0-9_]*):[ ]*\r?")
_INT_CELL = re.compile(r"[-+]?[0-9]{1,300}")
_FLOAT_CELL = re.compile(r"[-+]?(?:[0-9]{1,300}\.[0-9]{0,300}|\.[0-9]{1,300})(?:[eE][-+]?[0-9]{1,4})?"
                         r"|[-+]?[0-9]{1,300}[eE][-+]?[0-9]{1,4}")
_ROW = re.compile(r"- \[([-+0-9.eE, ]*)\][ ]*\r?")


def split_number_rows(text: str) -> tuple[str, dict]:
    """Take the top-level blocks of number rows out of a YAML document (for speed, :func:`_load_yaml_fast`).

    A block is a top-level key alone on its line (``world:``) followed directly by lines ``- [n, n, ...]``. Each
    row line becomes ``#`` (a comment: the line numbers of YAML's messages stay true, and YAML still sees the
    key); the rows are returned as the Python lists YAML builds (int cells as int, float cells as float, read
    as :data:`YAML_NUMBERS` reads them). Returns ``(text, {key: rows})``.

    >>> split_number_rows("a: 1\\nxy:\\n- [1, 2.5]\\n- [0400, -1e3]\\n")
    ('a: 1\\nxy:\\n#\\n#\\n', {'xy': [[1, 2.5], [400, -1000.0]]})
    """
    if "\n- [" not in text:
        return text, {}
    lines = text.split("\n")
    tables: dict = {}
    i = 0
    while i < len(lines):
        key = _TOP_KEY.fullmatch(lines[i])
        i += 1
        if key is None or key.group(1) in tables:  # a second block of a key: YAML reads it (and refuses it)
            continue
        rows, end = _number_rows(lines, i)
        if rows:
            for k in range(i, end):
                lines[k] = "#\r" if lines[k].endswith("\r") else "#"
            tables[key.group(1)] = rows
        i = max(i, end)
    return ("\n".join(lines), tables) if tables else (text, {})


def _load_yaml_fast(text: str, source: str):
    """:func:`load_yaml` with :class:`SafeUniqueLoader`, the blocks of number rows read by
    :func:`split_number_rows` (PyYAML's pure-Python loader needs about 60 times the text's memory and 450 us per
    row of a point list; this about 3 us). The result is the one YAML gives: the rows are used only when YAML
    reads each of their keys as a top-level key holding nothing else (null); otherwise, and on any error, the
    whole text is read by YAML.
    """
    short, tables = split_number_rows(text)
    if not tables:
        return load_yaml(text, SafeUniqueLoader, source)
    try:
        data = load_yaml(short, SafeUniqueLoader, source)
    except InputError:
        data = None
    if not (isinstance(data, dict) and all(data.get(key, "") is None for key in tables)):
        return load_yaml(text, SafeUniqueLoader, source)
    data.update(tables)
    return data


def _number_rows(lines: list[str], start: int) -> tuple[list, int]:
    """The rows of numbers ``- [..]`` from line ``start`` on, and the index of the first line that is not one."""
    rows = []
    k = start
    for k in range(start, len(lines) + 1):  # a loop over rows: each is parsed as YAML would build it
        m = _ROW.fullmatch(lines[k]) if k < len(lines) else None
        row = _number_cells(m.group(1)) if m else None
        if row is None:
            break
        rows.append(row)
    return rows, k


def _number_cells(cells: str) -> list | None:
    out = []
    for cell in cells.split(","):
        c = cell.strip(" ")
        if _INT_CELL.fullmatch(c):
            out.append(int(c, 10))
        elif _FLOAT_CELL.fullmatch(c):
            out.append(float(c))
        else:
            return None
    return out


def check_yaml_size(text: str, source: str) -> None:
    """InputError when ``text`` is more than :data:`MAX_YAML_BYTES` of UTF-8."""
    n = len(text)
    if n > MAX_YAML_BYTES // 4:  # only then is the exact byte count worth computing
        n = len(text.encode("utf-8", "surrogatepass"))
    if n > MAX_YAML_BYTES:
        raise InputError(f"YAML/JSON document is {_size(n)}, larger than the {_size(MAX_YAML_BYTES)} limit "
                         "(use a plain numeric table for large point sets)", source=source)


def _json(text: str, source: str):
    """The parsed JSON object when ``text`` is a JSON object (fast, no aliases), else None (then YAML reads it)."""
    if not text.lstrip().startswith("{"):
        return None

    def unique(pairs):
        keys = [k for k, _ in pairs]
        if len(set(keys)) != len(keys):
            dup = next(k for k in keys if keys.count(k) > 1)
            raise InputError(f"cannot parse YAML/JSON: duplicate key {dup!r}", source=source)
        return dict(pairs)

    try:
        return json.loads(text, object_pairs_hook=unique)
    except (json.JSONDecodeError, RecursionError):  # e.g. YAML flow style {a: 1}: the YAML loader decides
        return None


def load_yaml(text: str, loader_cls, source: str, what: str = "YAML/JSON", lines_before: int = 0):
    """Compose ``text`` with ``loader_cls`` (a SafeLoader subclass), refuse alias bombs and recursive or
    too deeply nested documents, then construct it. Every failure is an InputError "cannot parse ``what``: ..."
    naming ``source`` (and the line, counting ``lines_before`` lines stripped off before ``text``).
    """
    loader = None
    try:
        loader = loader_cls(text)  # its reader already refuses some characters
        node = loader.get_single_node()
        if node is None:
            return None
        _check_aliases(node, source)
        return loader.construct_document(node)
    except RecursionError:
        raise InputError("cannot parse YAML: nested too deeply", source=source) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 + lines_before if mark is not None else None
        problem = getattr(exc, "problem", None) or f"invalid {what.split('/')[0]}"
        raise InputError(f"cannot parse {what}: {problem}", source=source, line=line) from None
    except InputError:
        raise
    except (ValueError, OverflowError, TypeError) as exc:  # SafeLoader's constructors: 2001-02-30, !!int abc
        raise InputError(f"cannot parse {what}: a value cannot be read ({exc})", source=source) from None
    finally:
        if loader is not None:
            loader.dispose()


def _check_aliases(root, source: str) -> None:
    """Refuse a node graph whose aliases expand it beyond ``2 * unique nodes + MAX_ALIAS_NODES`` nodes,
    or that refers to itself (an anchor used inside its own value).

    The expanded size is counted without expanding: each distinct node's size is computed once
    (post-order over the graph, iteratively so that no recursion limit is hit).
    """
    size: dict[int, int] = {}
    on_path: set[int] = set()
    stack = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        nid = id(node)
        if children_done:
            on_path.discard(nid)
            size[nid] = 1 + sum(size[id(c)] for c in _children(node))
            continue
        if nid in size:
            continue
        if nid in on_path:
            raise InputError("cannot parse YAML: a recursive alias (an anchor used inside its own value)",
                             source=source)
        on_path.add(nid)
        stack.append((node, True))
        for child in _children(node):
            if id(child) in on_path:
                raise InputError("cannot parse YAML: a recursive alias (an anchor used inside its own value)",
                                 source=source)
            if id(child) not in size:
                stack.append((child, False))
    limit = 2 * len(size) + MAX_ALIAS_NODES
    if size[id(root)] > limit:
        raise InputError(f"cannot parse YAML: aliases expand the document to {size[id(root)]:.3g} nodes "
                         f"from {len(size)} (limit {limit}): an alias bomb?", source=source)


def _children(node):
    if isinstance(node, yaml.SequenceNode):
        return node.value
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return ()


def read_mapping(path) -> dict:
    """Read a YAML/JSON mapping from ``path`` (or ``-``) with safe loading."""
    return parse_mapping(read_text(path), source_name(path))


def get_array(mapping: dict, key: str, shape: tuple | None, source: str) -> np.ndarray:
    """``mapping[key]`` as a finite float array of ``shape`` (-1 for any length, None for any shape); InputError
    naming the key.

    Only numbers are taken: a string (``"1.5"``), a bool, null, bytes or a nested mapping anywhere in the value is
    refused (numpy would turn ``"1.5"`` and ``true`` into numbers without a word), and so is an integer beyond the
    float64 range (``10**400``).
    """
    if key not in mapping:
        raise InputError("missing key", source=source, key=key)
    value = mapping[key]
    if isinstance(value, np.ndarray) and value.dtype.kind in "fiu":  # an OpenCV matrix: numbers already
        arr = value.astype(np.float64)
    else:
        try:
            cells = np.array(value, dtype=object)
        except (TypeError, ValueError):
            raise InputError("must hold numbers only", source=source, key=key) from None
        is_number = np.frompyfunc(lambda v: isinstance(v, (int, float, np.integer, np.floating))
                                  and not isinstance(v, (bool, np.bool_)), 1, 1)
        numeric = np.asarray(is_number(cells), dtype=bool)
        if not numeric.all():
            bad = cells[tuple(np.argwhere(~numeric)[0])] if cells.ndim else cells.item()
            hint = " (a number in quotes, or an exponent without a dot, which YAML 1.1 reads as text: write 1.0e5)" \
                if isinstance(bad, str) and _is_float(bad) else ""
            raise InputError(f"must hold numbers only, got {bad!r:.40}{hint}", source=source, key=key)
        try:
            arr = cells.astype(np.float64)
        except OverflowError:
            raise InputError("holds a number beyond the float64 range", source=source, key=key) from None
    if shape is not None:
        ok = arr.ndim == len(shape) and all(w in (-1, s) for w, s in zip(shape, arr.shape, strict=False))
        if not ok:
            want = "(" + ", ".join("N" if w == -1 else str(w) for w in shape) + ")"
            raise InputError(f"must have shape {want}, got {tuple(arr.shape)}", source=source, key=key)
    if not np.all(np.isfinite(arr)):
        raise InputError("holds a non-finite value", source=source, key=key)
    return arr
