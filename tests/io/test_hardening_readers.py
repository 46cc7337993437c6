"""Property-based hardening of every text reader (issue 7): tables, point files, camera matrices, match files,
trajectories, chessboard corner files and options, and the CLI's ``--pixels`` reader.

The contract each property checks: a reader returns a valid result (finite float64 arrays of the documented
shapes, positive sizes, non-zero focal lengths) or raises an InputError whose message names the source file;
never another exception, never a NaN in a returned array. Inputs: random bytes as files (NUL bytes, invalid
UTF-8, a UTF-8 BOM), random text, tables with random shapes, ragged rows and odd cells (NaN, inf, 1e308,
1e-308, -0.0, hex floats, "nan" strings), random YAML structures at the keys the readers look for, and valid
files mutated one cell or one key at a time. The strategies and helpers here are also used by
``test_hardening_camera_files.py``.
"""

from __future__ import annotations

import itertools
import os
import tempfile

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from ptzcal.chessboard import MAX_BOARD_CORNERS, SQUARE_LIMITS_M, corners_from_rows, parse_board, parse_length
from ptzcal.errors import InputError, PtzcalError
from ptzcal.io import text as text_module
from ptzcal.io.images import read_matches
from ptzcal.io.matrices import parse_camera_matrix, read_camera_matrix, read_world_points
from ptzcal.io.points import parse_correspondences, read_correspondences
from ptzcal.io.text import get_array, looks_structured, parse_mapping, parse_table, read_mapping, read_table, read_text
from ptzcal.io.trajectory import read_trajectory
from ptzcal.model import MAX_PIXEL_VALUE, MIN_FOCAL_PX

#: cells that are numbers to Python's float but not to a careful reader, or nearly numbers
ODD_CELLS = ["nan", "NaN", "-nan", "inf", "-inf", "Infinity", "1e308", "-1e308", "1e309", "1e-308", "1e-400", "5e-324",
             "-0.0", "0x1p3", "0x10", "1_0", "+1", ".5", "5.", "1e", "--1", "1..2", "\u0661\u0662", "\uff11", "1\x00",
             "\x00", "abc", "", "1e5", "10" * 200, "TRUE", "null", "~", "'1'", "[1]", "{a: 1}", "\ufeff1"]

#: a YAML/JSON scalar of any type PyYAML's safe loader builds, plus numpy's and huge integers
yaml_scalars = st.one_of(
    st.none(), st.booleans(), st.integers(), st.sampled_from([10**400, -(10**400), 2**63, -(2**63) - 1, 0, -1]),
    st.floats(), st.sampled_from([1e308, -1e308, 1e-308, 5e-324, -0.0, float("nan"), float("inf")]),
    st.text(max_size=12), st.binary(max_size=8), st.sampled_from(ODD_CELLS))

#: nested YAML structures: lists and string-keyed mappings of the scalars above
yaml_values = st.recursive(yaml_scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=6), inner, max_size=4)), max_leaves=20)

#: random file contents: bytes with NULs, invalid UTF-8, optionally a UTF-8 BOM in front
random_bytes = st.one_of(
    st.binary(max_size=300),
    st.tuples(st.sampled_from([b"", b"\xef\xbb\xbf"]), st.binary(max_size=200)).map(b"".join),
    st.text(max_size=200).map(lambda t: t.encode("utf-8", "surrogatepass")),
)


@st.composite
def tables(draw, max_rows: int = 12, max_cols: int = 7, good_cols=None):
    """Text tables: random shapes, ragged rows, odd cells, separators, line endings, headers and comments.

    With ``good_cols`` most rows have that many columns (so that some examples get past the shape checks).
    """
    n = draw(st.integers(0, max_rows))
    width = good_cols if good_cols is not None else draw(st.integers(1, max_cols))
    cell = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                     st.floats(-1e6, 1e6).map(lambda v: f"{v:.9g}"), st.integers(-10**30, 10**30).map(str),
                     st.sampled_from(ODD_CELLS))
    good_cell = st.floats(-1e6, 1e6).map(lambda v: f"{v:.9g}")
    rows = []
    for _ in range(n):
        ragged = draw(st.integers(0, 9)) == 0
        k = draw(st.integers(0, max_cols)) if ragged else width
        odd = draw(st.integers(0, 5)) == 0
        rows.append([draw(cell if odd else good_cell) for _ in range(k)])
    sep = draw(st.sampled_from([" ", "\t", ",", ", ", ";", "  ", " ,\t"]))
    end = draw(st.sampled_from(["\n", "\r\n", "\r", "\n\n", "\x0b", "\x0c", "\u2028", "\x85"]))
    lines = [sep.join(r) for r in rows]
    if draw(st.booleans()):
        lines.insert(0, draw(st.sampled_from(["X Y Z u v", "u v", "# header", "name, value", "u1 v1 u2 v2", "1 x"])))
    if lines and draw(st.booleans()):
        i = draw(st.integers(0, len(lines) - 1))
        lines[i] += draw(st.sampled_from(["  # comment", "#", " # 1 2 3"]))
    text = end.join(lines) + (end if draw(st.booleans()) else "")
    return text


_counter = itertools.count()


def write(folder, content) -> str:
    """A new file in ``folder`` holding ``content`` (bytes, or str written as UTF-8): its path as a str."""
    path = os.path.join(folder, f"f{next(_counter)}.txt")
    data = content if isinstance(content, bytes) else content.encode("utf-8", "surrogatepass")
    with open(path, "wb") as fh:
        fh.write(data)
    return path


@pytest.fixture(scope="module")
def scratch():
    """One folder per test module (hypothesis runs many examples per test; a function fixture is not reset)."""
    with tempfile.TemporaryDirectory(prefix="ptzcal-hardening-") as d:
        yield d


def outcome(call, source: str):
    """Run ``call()``: its result, or None when it raised an InputError naming ``source``.

    Any other exception fails the test (it propagates); so does a PtzcalError that is not an InputError or
    whose message does not name the source.
    """
    try:
        return call()
    except PtzcalError as exc:
        assert isinstance(exc, InputError), f"{type(exc).__name__} from a reader: {exc}"
        assert str(source) in str(exc), f"the message does not name {source!r}: {exc}"
        return None


def assert_finite_array(arr, shape) -> None:
    """``arr`` is a float64 ndarray of ``shape`` (-1 for any length) with only finite values."""
    assert isinstance(arr, np.ndarray) and arr.dtype == np.float64, type(arr)
    assert arr.ndim == len(shape) and all(w in (-1, s) for w, s in zip(shape, arr.shape, strict=True)), arr.shape
    assert np.all(np.isfinite(arr)), arr


# ---------------------------------------------------------------------------------------------------
# io.text


@given(content=random_bytes)
def test_read_text_random_bytes(scratch, content):
    path = write(scratch, content)
    got = outcome(lambda: read_text(path), path)
    assert got is None or isinstance(got, str) and not got.startswith("\ufeff")


@given(text=st.text(max_size=200))
def test_looks_structured_is_a_bool(text):
    assert looks_structured(text) in (True, False)


NCOLS = st.sampled_from([None, 1, 2, 3, 4, 5, (3, 5), (2, 4)])


def _allowed(ncols):
    return None if ncols is None else (ncols,) if isinstance(ncols, int) else ncols


@given(text=st.one_of(tables(), st.text(max_size=200)), ncols=NCOLS, finite=st.booleans())
def test_parse_table_valid_or_input_error(text, ncols, finite):
    got = outcome(lambda: parse_table(text, ncols, "t.txt", finite=finite), "t.txt")
    if got is None:
        return
    assert isinstance(got, np.ndarray) and got.dtype == np.float64 and got.ndim == 2 and got.shape[0] >= 1
    allowed = _allowed(ncols)
    assert allowed is None or got.shape[1] in allowed
    if finite:
        assert np.all(np.isfinite(got))


@given(text=tables(), ncols=NCOLS, finite=st.booleans())
def test_parse_table_fast_reader_agrees_with_the_validating_loop(text, ncols, finite):
    """np.loadtxt (the fast path) must read exactly what the validating loop reads, or leave the file to it."""
    fast = outcome(lambda: parse_table(text, ncols, "t.txt", finite=finite), "t.txt")
    with pytest.MonkeyPatch.context() as m:
        m.setattr(text_module, "_fast_table", lambda *_: None)
        slow = outcome(lambda: parse_table(text, ncols, "t.txt", finite=finite), "t.txt")
    assert (fast is None) == (slow is None), (fast, slow)
    if fast is not None:
        np.testing.assert_array_equal(fast, slow)


@given(rows=hnp.arrays(np.float64, hnp.array_shapes(min_dims=2, max_dims=2, max_side=6),
                       elements=st.floats(allow_nan=False, allow_infinity=False)),
       sep=st.sampled_from([" ", ",", "\t", ";"]), header=st.booleans())
def test_parse_table_reads_back_any_finite_table(rows, sep, header):
    """The positive side: every finite table written with repr round-trips exactly (1e308, 5e-324, -0.0 too)."""
    text = ("a b\n" if header else "") + "\n".join(sep.join(repr(float(v)) for v in r) for r in rows) + "\n"
    got = parse_table(text, rows.shape[1], "t.txt", finite=True)
    np.testing.assert_array_equal(got, rows)
    assert np.array_equal(np.signbit(got), np.signbit(rows))


@pytest.mark.parametrize("cell", ["nan", "inf", "-inf", "1e309", "NaN", "Infinity"])
def test_parse_table_finite_names_the_line_and_cell(cell):
    with pytest.raises(InputError, match=rf"t.txt:3: expected finite numbers, got a non-finite value '{cell}'"):
        parse_table(f"u v\n1 2\n3 {cell}\n", 2, "t.txt", finite=True)
    assert not np.all(np.isfinite(parse_table(f"u v\n1 2\n3 {cell}\n", 2, "t.txt")))  # the default keeps them


def test_parse_table_odd_line_breaks_are_line_breaks():
    """str.splitlines breaks at \\v, \\f, \\x1c.. and U+2028; np.loadtxt did not (it read 1 row of 4)."""
    for brk in ["\x0b", "\x0c", "\x1c", "\x85", "\u2028"]:
        assert parse_table(f"1 2{brk}3 4\n", None, "t.txt").tolist() == [[1, 2], [3, 4]]
    # old-Mac \r line ends with a comment: np.loadtxt read the comment up to the next \n, dropping the rows after it
    assert parse_table("1 2 # c\r3 4\r5 6\r", 2, "t.txt").tolist() == [[1, 2], [3, 4], [5, 6]]


@given(content=random_bytes, ncols=NCOLS)
def test_read_table_random_bytes(scratch, content, ncols):
    path = write(scratch, content)
    got = outcome(lambda: read_table(path, ncols, finite=True), path)
    if got is not None:
        assert_finite_array(got, (-1, -1))


@given(value=yaml_values, shape=st.sampled_from([(-1,), (3,), (-1, 3), (-1, 2), (3, 4), None]))
def test_get_array_random_structures(value, shape):
    got = outcome(lambda: get_array({"k": value}, "k", shape, "m.yaml"), "m.yaml")
    if got is not None:
        assert_finite_array(got, shape if shape is not None else (-1,) * got.ndim)


@given(arr=hnp.arrays(np.float64, hnp.array_shapes(min_dims=1, max_dims=3, max_side=5),
                      elements=st.floats(allow_nan=False, allow_infinity=False)), ints=st.booleans())
def test_get_array_takes_every_finite_nested_list(arr, ints):
    value = np.trunc(np.clip(arr, -1e15, 1e15)).astype(np.int64).tolist() if ints else arr.tolist()
    got = get_array({"k": value}, "k", (-1,) * arr.ndim, "m.yaml")
    np.testing.assert_array_equal(got, np.asarray(value, dtype=np.float64))


@pytest.mark.parametrize("value, message", [
    (["1", 2], r"must hold numbers only, got '1' \(a number in quotes"),
    ([True, 2], "must hold numbers only, got True"),
    ([None, 2], "must hold numbers only, got None"),
    (b"12", "must hold numbers only, got b'12'"),
    ([[1, 2], [3]], "must hold numbers only"),
    ([10**400, 1], "holds a number beyond the float64 range"),
    ([float("nan"), 1], "holds a non-finite value"),
    ({"a": 1}, "must hold numbers only"),
])
def test_get_array_refuses_what_numpy_would_convert(value, message):
    with pytest.raises(InputError, match=rf"m.yaml: key 'k': {message}"):
        get_array({"k": value}, "k", (-1,), "m.yaml")


@given(content=st.one_of(random_bytes, yaml_values.map(lambda v: yaml.safe_dump({"a": v, "b": [v]}).encode())))
def test_read_mapping_random_files(scratch, content):
    path = write(scratch, content)
    got = outcome(lambda: read_mapping(path), path)
    assert got is None or isinstance(got, dict)


# ---------------------------------------------------------------------------------------------------
# io.points

RIG = open("samples/rig.txt").read() if os.path.exists("samples/rig.txt") else \
    "X Y Z u v\n" + "\n".join(f"{i} {i % 3} {i % 5} {10 * i} {7 * i}" for i in range(12)) + "\n"


def _check_correspondences(got):
    if got is not None:
        world, image, source = got
        assert_finite_array(world, (-1, 3))
        assert_finite_array(image, (world.shape[0], 2))
        assert world.shape[0] >= 1 and isinstance(source, str)


@st.composite
def mutated_rig(draw):
    """samples/rig.txt with one cell replaced by an odd cell, or one row cut short or lengthened."""
    lines = RIG.splitlines()
    i = draw(st.integers(1, len(lines) - 1))
    cells = lines[i].split()
    how = draw(st.sampled_from(["cell", "short", "long"]))
    if how == "cell":
        cells[draw(st.integers(0, len(cells) - 1))] = draw(st.sampled_from(ODD_CELLS))
    elif how == "short":
        cells = cells[:draw(st.integers(0, len(cells) - 1))]
    else:
        cells.append(draw(st.sampled_from(["1", "nan", "x"])))
    lines[i] = " ".join(cells)
    return "\n".join(lines) + "\n"


@given(text=st.one_of(tables(good_cols=5), mutated_rig(), st.text(max_size=200)))
def test_parse_correspondences_tables(text):
    _check_correspondences(outcome(lambda: parse_correspondences(text, "rig.txt"), "rig.txt"))


@given(world=yaml_values, image=yaml_values, good=st.sampled_from(["none", "world", "image"]))
def test_parse_correspondences_yaml_wrong_types(world, image, good):
    data = {"world": [[0, 0, 1], [1, 2, 3]] if good == "world" else world,
            "image": [[1, 2], [3, 4]] if good == "image" else image}
    text = yaml.safe_dump(data)
    _check_correspondences(outcome(lambda: parse_correspondences(text, "rig.yaml"), "rig.yaml"))


@given(content=random_bytes, second=random_bytes)
def test_read_correspondences_random_files(scratch, content, second):
    one, two = write(scratch, content), write(scratch, second)
    _check_correspondences(outcome(lambda: read_correspondences(one), one))
    _check_correspondences(outcome(lambda: read_correspondences(world_path=one, image_path=two), one))


@given(world=tables(good_cols=3), image=tables(good_cols=2))
def test_read_correspondences_two_tables(scratch, world, image):
    w, i = write(scratch, world), write(scratch, image)
    got = outcome(lambda: read_correspondences(world_path=w, image_path=i), "")
    _check_correspondences(got)


# ---------------------------------------------------------------------------------------------------
# io.matrices


def _check_camera_matrix(got):
    if got is not None:
        assert_finite_array(got.matrix, (3, 4))
        if got.points is not None:
            assert_finite_array(got.points, (-1, 3))
            assert got.points_from in ("points_centroid", "world")


P = [[800.0, 0.0, 320.0, 10.0], [0.0, 800.0, 240.0, -5.0], [0.0, 0.0, 1.0, 4.0]]


@st.composite
def matrix_files(draw):
    """Camera-matrix files: tables, YAML with random values at camera_matrix / projection_matrix /
    points_centroid / world, {rows, cols, data} mappings and OpenCV matrices with wrong rows/cols/data."""
    kind = draw(st.sampled_from(["table", "yaml", "rcd", "opencv"]))
    if kind == "table":
        return draw(tables(max_rows=5, good_cols=4))
    key = draw(st.sampled_from(["camera_matrix", "projection_matrix"]))
    rows = draw(st.one_of(st.just(3), yaml_scalars))
    cols = draw(st.one_of(st.just(4), yaml_scalars))
    odd_lists = st.lists(st.sampled_from([*ODD_CELLS, "1.5"]), max_size=13)
    data = draw(st.one_of(st.just(sum(P, [])), yaml_values, odd_lists))
    if kind == "opencv":
        dump = lambda v: yaml.safe_dump(v, default_flow_style=True).strip().removesuffix("...").strip()  # noqa: E731
        text = (f"%YAML:1.0\n---\n{key}: !!opencv-matrix\n   rows: {dump(rows)}\n   cols: {dump(cols)}\n"
                f"   dt: d\n   data: {dump(data)}\n")
        return text
    value = draw(st.one_of(yaml_values, st.just(P))) if kind == "yaml" else {"rows": rows, "cols": cols, "data": data}
    doc = {key: value}
    if draw(st.booleans()):
        doc[draw(st.sampled_from(["points_centroid", "world"]))] = draw(st.one_of(yaml_values, st.just([1, 2, 3])))
    return yaml.safe_dump(doc)


@given(text=st.one_of(matrix_files(), st.text(max_size=100)))
def test_parse_camera_matrix_random(text):
    _check_camera_matrix(outcome(lambda: parse_camera_matrix(text, "m.yaml"), "m.yaml"))


@given(content=random_bytes)
def test_read_camera_matrix_random_bytes(scratch, content):
    path = write(scratch, content)
    _check_camera_matrix(outcome(lambda: read_camera_matrix(path), path))


@pytest.mark.parametrize("value", [
    "{rows: -3, cols: -4, data: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]}",  # reshape(-3, -4) was a ValueError
    "{rows: '3', cols: 4, data: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]}",
    "{rows: 3.5, cols: 4, data: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]}",
    "{rows: true, cols: 12, data: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]}",
    "[[1" + "0" * 400 + ", 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 2]]",  # 10**400 was an OverflowError
    "[['1', 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 2]]",
])
def test_parse_camera_matrix_bad_values(value):
    with pytest.raises(InputError, match="m.yaml: key 'camera_matrix': "):
        parse_camera_matrix(f"camera_matrix: {value}\n", "m.yaml")


@pytest.mark.parametrize("rows, cols", [("-2", "-2"), ("2.5", "2"), ("a", "2"), ("[2]", "2")])
def test_opencv_matrix_bad_rows_cols(rows, cols):
    text = f"%YAML:1.0\ncamera_matrix: !!opencv-matrix\n  rows: {rows}\n  cols: {cols}\n  dt: d\n  data: [1, 2, 3, 4]\n"
    with pytest.raises(InputError, match=r"m.yaml:\d+: cannot parse OpenCV YAML: opencv-matrix needs rows and cols"):
        parse_camera_matrix(text, "m.yaml")


@given(content=st.one_of(random_bytes, tables(good_cols=3).map(str.encode), tables(good_cols=5).map(str.encode)))
def test_read_world_points(scratch, content):
    path = write(scratch, content)
    got = outcome(lambda: read_world_points(path), path)
    if got is not None:
        assert_finite_array(got, (-1, 3))


# ---------------------------------------------------------------------------------------------------
# io.images.read_matches (read_image is covered by the lead's image tests)


@given(content=st.one_of(random_bytes, tables(max_rows=14, good_cols=4).map(str.encode)))
def test_read_matches_shapes(scratch, content):
    path = write(scratch, content)
    got = outcome(lambda: read_matches(path), path)
    if got is not None:
        pts1, pts2 = got
        assert pts1.dtype == pts2.dtype == np.float64 and pts1.shape == pts2.shape and pts1.shape[1] == 2
        assert pts1.shape[0] >= 8


def test_read_matches_refuses_nan(scratch):
    path = write(scratch, "u1 v1 u2 v2\n" + "1 2 3 4\n" * 7 + "nan 2 3 4\n")
    with pytest.raises(InputError, match="non-finite"):
        read_matches(path)


# ---------------------------------------------------------------------------------------------------
# io.trajectory


@st.composite
def trajectories(draw):
    n = draw(st.integers(0, 6))
    cell = st.one_of(st.floats(-360, 360).map(repr), st.floats(1, 1e5).map(repr), st.sampled_from(ODD_CELLS))
    rows = [" ".join(([draw(st.sampled_from(["img/1.jpg", "f 1", "1", "#"]))] if draw(st.booleans()) else [])
                     + [draw(cell) for _ in range(draw(st.sampled_from([3, 3, 3, 2, 4])))]) for _ in range(n)]
    header = draw(st.sampled_from(["", "name pan tilt focal\n", "frames: 3\n"]))
    return header + "\n".join(rows) + "\n"


@given(content=st.one_of(random_bytes, trajectories().map(str.encode)))
def test_read_trajectory(scratch, content):
    path = write(scratch, content)
    got = outcome(lambda: read_trajectory(path), path)
    if got is not None:
        pan, tilt, focal = got
        for a in got:
            assert_finite_array(a, (pan.shape[0],))
        assert pan.shape[0] >= 2 and np.all((focal >= MIN_FOCAL_PX) & (focal <= MAX_PIXEL_VALUE))


@pytest.mark.parametrize("row", ["a.jpg 1 2 5e-324", "a.jpg 1 2 1e300", "a.jpg 1e300 2 1000", "a.jpg 1 2 1e309"])
def test_read_trajectory_absurd_rows(scratch, row):
    path = write(scratch, f"a.jpg 0 0 1000\n{row}\n")
    with pytest.raises(InputError, match=rf"{path}:2: pan, tilt must be"):
        read_trajectory(path)


# ---------------------------------------------------------------------------------------------------
# chessboard: corner files and the --chessboard / --square options


@given(table=st.one_of(
    hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=9)),
    st.lists(st.lists(st.floats(), min_size=2, max_size=8), min_size=1, max_size=5).filter(
        lambda rows: len({len(r) for r in rows}) == 1)),
    dims=st.sampled_from([2, 3]))
def test_corners_from_rows(table, dims):
    try:
        got = corners_from_rows(table, dims)
    except InputError:
        return
    assert_finite_array(got, (-1, dims))


@given(content=st.one_of(random_bytes, tables(max_rows=6, good_cols=8).map(str.encode)), dims=st.sampled_from([2, 3]))
def test_corner_files_through_read_table(scratch, content, dims):
    """How calibrate --corners reads a file: read_table, then corners_from_rows (the CLI adds the file name)."""
    path = write(scratch, content)
    table = outcome(lambda: read_table(path), path)
    if table is not None:
        try:
            assert_finite_array(corners_from_rows(table, dims), (-1, dims))
        except InputError:
            pass


@given(text=st.one_of(st.text(max_size=20), st.from_regex(r"\s*[0-9]*\.?[0-9]+([eE][-+]?[0-9]{1,4})?\s*(mm|cm|m)?\s*",
                                                            fullmatch=True)))
def test_parse_length(text):
    try:
        v = parse_length(text)
    except InputError:
        return
    assert isinstance(v, float) and SQUARE_LIMITS_M[0] <= v <= SQUARE_LIMITS_M[1]


@given(text=st.one_of(st.text(max_size=20), st.from_regex(r"\s*[0-9]{1,25}\s*[xX]\s*[0-9]{1,25}\s*", fullmatch=True)))
def test_parse_board(text):
    try:
        cols, rows = parse_board(text)
    except InputError:
        return
    assert all(isinstance(n, int) and 2 <= n <= MAX_BOARD_CORNERS for n in (cols, rows))


@pytest.mark.parametrize("text", ["1e400", "1e-320mm", "1e7"])
def test_parse_length_absurd(text):
    with pytest.raises(InputError, match="square size must be"):
        parse_length(text)


# ---------------------------------------------------------------------------------------------------
# the CLI's file readers that are importable: center/predict --pixels


@given(content=st.one_of(random_bytes, tables(good_cols=2).map(str.encode)))
def test_center_pixels_file(scratch, content):
    from ptzcal.cli.center import read_pixels

    path = write(scratch, content)
    got = outcome(lambda: read_pixels(None, None, path), path)
    if got is not None:
        px, single, source = got
        assert_finite_array(px, (-1, 2))
        assert px.shape[0] >= 1 and single is False and source == path


@settings(deadline=None)
@given(value=yaml_values)
def test_parse_mapping_random_structures(value):
    """parse_mapping is the lead's (being edited); the property is here because every YAML reader goes through it."""
    text = yaml.safe_dump({"k": value, "l": [value, {"m": value}]})
    got = outcome(lambda: parse_mapping(text, "m.yaml"), "m.yaml")
    assert got is None or isinstance(got, dict)
