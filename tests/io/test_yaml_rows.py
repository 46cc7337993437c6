"""The fast reading of number rows in YAML documents (io.text.split_number_rows) gives what YAML gives.

Every document is read twice: by ``parse_mapping`` (with the fast path) and by the YAML loader alone
(``load_yaml(text, SafeUniqueLoader)``); the results, or the error messages, must be identical.
"""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.errors import InputError
from ptzcal.io.points import parse_correspondences
from ptzcal.io.text import SafeUniqueLoader, load_yaml, parse_mapping, split_number_rows

#: cells a row may hold: plain decimals (the fast path), and everything it must leave to YAML
CELLS = ["1", "-2", "+3", "0400", "-0400", "2.5", "1.", ".5", "-.5", "1e5", "1E-3", "1.5e+2", "0", "-0.0",
         "1_000", "0x10", "0b11", ".inf", "-.inf", ".nan", "13:20", "abc", "'4'", "1e", "", "1" * 400, "9e999"]
#: lines that may follow or interrupt a block of rows
OTHER = ["", "# a comment", "b: 2", "c:", "  - [1, 2]", "- abc", "- [1, 2] # c", "- [1, 2]\r", "x: 'a", "  b'",
         "x: \"abc", "w:", "---", "d: [1, 2]", "- []", "- [1, 2,]", "\t- [1]"]


def _both(text: str):
    out = []
    for read in (lambda t: parse_mapping(t, "f.yaml"), lambda t: load_yaml(t, SafeUniqueLoader, "f.yaml")):
        try:
            out.append(("ok", read(text)))
        except InputError as exc:
            out.append(("error", str(exc)))
    return out


def _row(rng) -> str:
    k = int(rng.integers(1, 4))
    plain = rng.random() < 0.8
    cells = rng.choice(CELLS[:13] if plain else CELLS, size=k)
    return "- [" + ", ".join(cells) + "]"


def _document(rng) -> str:
    lines = []
    for _ in range(int(rng.integers(1, 5))):
        lines.append(str(rng.choice(["w:", "image:", "world:", "a: 1", "w:  "])))
        for _ in range(int(rng.integers(0, 5))):
            lines.append(_row(rng) if rng.random() < 0.8 else str(rng.choice(OTHER)))
    return "\n".join(lines) + str(rng.choice(["\n", "", "\n\n"]))


def test_random_documents_read_as_yaml_reads_them():
    rng = np.random.default_rng(12)
    fast_used = 0
    for _ in range(1500):
        text = _document(rng)
        if "\r" in text:  # one line ending per document
            text = text.replace("\r", "").replace("\n", "\r\n")
        fast, plain = _both(text)
        assert repr(fast) == repr(plain), text  # repr: nan, and int against float
        fast_used += bool(split_number_rows(text)[1]) and fast[0] == "ok"
    assert fast_used > 200  # the fast path was taken, not only the fallback


@pytest.mark.parametrize("text", [
    "w:\n- [1, 2]\nw:\n- [3]\n",  # a duplicated key: refused naming its line
    "x: \"abc\nw:\n- [1, 2]\ny: 1\"\n",  # rows inside a quoted scalar stay text
    "w:\n- [1, 2]\n- abc\n",  # the sequence goes on: YAML reads all of it
    "w:\n- [1, 2]\n\n- [3]\n",
    "w:\n- [1, 13:20]\n",  # base 60 is text (refused later as not a number)
    "w:\n- [1, 0400]\n",  # 400, not octal
    "w:\n- [1, 2]\n  - [3]\n",  # a syntax error: YAML's message and line
])
def test_edge_documents(text):
    fast, plain = _both(text)
    assert repr(fast) == repr(plain)


def test_point_file_rows_are_numbers_of_the_right_kind():
    world, image, _ = parse_correspondences("world:\n" + "- [0, 1.5, 2]\n" * 6 + "image:\n" + "- [0400, 1e3]\n" * 6,
                                            "p.yaml")
    assert world.tolist() == [[0.0, 1.5, 2.0]] * 6 and image.tolist() == [[400.0, 1000.0]] * 6
    text = "world:\n- [0, 1.5, 2]\nimage:\n- [1, 13:20]\n"
    with pytest.raises(InputError, match="13:20"):
        parse_correspondences(text, "p.yaml")
