"""ptzcal.io.text.parse_table: numpy's fast reader and the validating loop give the same tables."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ptzcal.errors import InputError
from ptzcal.io import text as text_mod
from ptzcal.io.text import parse_table
from tests.conftest import ROOT


def _slow(text, ncols):
    """The validating loop alone (the fast path switched off)."""
    saved = text_mod._fast_table
    text_mod._fast_table = lambda *_: None
    try:
        return parse_table(text, ncols, "t.txt")
    finally:
        text_mod._fast_table = saved


@pytest.mark.parametrize("text", [
    "1 2\n3 4\n",
    "u v\n1 2\n3 4\n",
    "# comment\n\nu, v\n1,2\n3;4  # trailing\n\n5\t6\n",
    "1 2 3\r\n4 5 6\r\n",
    "7 8\n",
])
def test_fast_reader_matches_validating_loop(text):
    fast = parse_table(text, None, "t.txt")
    np.testing.assert_array_equal(fast, _slow(text, None))
    assert text_mod._fast_table(text, None) is not None  # the fast path was taken


def test_fast_reader_on_a_large_random_table(rng):
    table = rng.normal(0, 1e3, (5000, 5))
    text = "X Y Z u v\n" + "\n".join(" ".join(f"{v:.17g}" for v in row) for row in table) + "\n"
    np.testing.assert_array_equal(parse_table(text, 5, "t.txt"), table)


@pytest.mark.parametrize("text, message", [
    ("1 2\n3\n", "t.txt:2: expected 2 columns like the first row, got 1"),
    ("1 2\n3 x\n", "t.txt:2: not a number: 'x'"),
    ("1 2 3\n", "t.txt:1: expected 2 columns, got 3"),
    ("# only a comment\n", "t.txt: no numeric rows found"),
    ("u v\nw z\n", "t.txt:2: not a number: 'w'"),
])
def test_bad_tables_still_name_the_line(text, message):
    with pytest.raises(InputError) as exc:
        parse_table(text, 2, "t.txt")
    assert str(exc.value) == message


def test_byte_order_mark_is_not_taken_for_a_header(tmp_path):
    # a BOM (Windows tools) before "1 2" made the first row look non-numeric: it was dropped as a header
    p = tmp_path / "pixels.csv"
    p.write_bytes(b"\xef\xbb\xbf1,2\n3,4\n")
    from ptzcal.io.text import read_table

    np.testing.assert_array_equal(read_table(p, 2), [[1.0, 2.0], [3.0, 4.0]])


def test_binary_standard_input_is_refused(runner, cli):
    res = runner.invoke(cli, ["decompose", "-"], input=b"\x89PNG\r\n\x1a\n\xff\xfe\x00\x01" * 8)
    assert res.exit_code == 1 and res.stderr == "ptzcal: error: <stdin>: not a text file (cannot decode as UTF-8)\n"
    model = str(ROOT / "samples" / "ptz_model.yaml")
    res = runner.invoke(cli, ["center", "--pixels", "-", "--intrinsics", model, "--clamp"],
                        input=b"\xef\xbb\xbf639.5 359.5\n")
    assert res.exit_code == 0, res.stderr
    assert res.stdout.startswith("- u: 639.5\n  v: 359.5\n")


def test_a_broken_first_row_is_an_error_not_a_dropped_header():
    with pytest.raises(InputError) as exc:
        parse_table("1 2a\n3 4\n", 2, "t.txt")
    assert str(exc.value) == "t.txt:1: not a number: '2a'"
    np.testing.assert_array_equal(parse_table("x1 y1\n1 2\n", 2, "t.txt"), [[1.0, 2.0]])  # words: a header


def test_a_key_given_twice_is_an_error_naming_the_line():
    from ptzcal.io.text import parse_mapping

    with pytest.raises(InputError) as exc:
        parse_mapping("intrinsics:\n  fx: 1000\n  fy: 1000\n  fx: 1200\n", "cam.yaml")
    assert str(exc.value) == "cam.yaml:4: cannot parse YAML/JSON: duplicate key 'fx'"
    with pytest.raises(InputError, match="duplicate key 'a'"):
        parse_mapping('{"a": 1, "a": 2}', "x.json")
    # the same key in different mappings, and YAML merge keys, are fine
    assert parse_mapping("a: {x: 1}\nb: {x: 2}\n", "ok.yaml") == {"a": {"x": 1}, "b": {"x": 2}}
    assert parse_mapping("base: &b {x: 1}\nc:\n  <<: *b\n  y: 2\n", "ok.yaml")["c"] == {"x": 1, "y": 2}


def test_one_huge_line_costs_memory_in_proportion_to_its_file():
    """A 6 MB line of numbers (10^6 cells) where 5 columns are expected: the error at once, with a peak
    well below the 100 MB it took (a string per cell, and numpy's reader at ~15 bytes per character)."""
    import tracemalloc

    text = "X Y Z u v\n0 0 1 2 3\n" + " ".join(["1.5"] * 1_000_000) + "\n"
    tracemalloc.start()
    try:
        with pytest.raises(InputError, match=r"big\.txt:3: expected 5 columns like the first row, got 1000000"):
            parse_table(text, 5, "big.txt", finite=True)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 3 * len(text), peak


@given(st.lists(st.integers(0, 30), max_size=40), st.integers(1, 12))
def test_long_line_scan(lengths, limit):
    text = "\n".join("x" * n for n in lengths)
    assert text_mod._has_long_line(text, limit) == any(n > limit for n in lengths)


@given(st.lists(st.lists(st.sampled_from(["1", "2.5", "x", "nan", "a,b", "#c"]), min_size=1, max_size=8), min_size=1,
                max_size=5), st.sampled_from([2, 3, (3, 5)]))
def test_table_errors_do_not_depend_on_the_cell_cap(rows, ncols):
    """The capped split (issue 12) gives the same rows or the same message as splitting every cell."""
    text = "\n".join(" ".join(r) for r in rows) + "\n"

    def outcome():
        try:
            return repr(parse_table(text, ncols, "t.txt").tolist())  # repr: nan == nan
        except InputError as exc:
            return str(exc)

    capped = outcome()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(text_mod, "_split_cells", lambda line, cap: ([c for c in text_mod._SPLIT.split(line) if c], None))
        uncapped = outcome()
    if "not a number" not in uncapped:
        assert capped == uncapped
    else:  # a too-wide row with a word in it: the width is reported first now
        assert "columns" in capped or capped == uncapped
