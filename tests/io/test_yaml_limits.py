"""YAML/JSON safety limits: alias bombs, recursive aliases, deep nesting, document size, tags."""

from __future__ import annotations

import pytest

from ptzcal.errors import InputError
from ptzcal.io import text as text_io
from ptzcal.io.text import parse_opencv_yaml


def billion_laughs(levels: int = 9, width: int = 9) -> str:
    lines = ["l0: &l0 [" + ", ".join(["lol"] * width) + "]"]
    for i in range(1, levels):
        lines.append(f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * width) + "]")
    return "\n".join(lines) + f"\ncamera_matrix: *l{levels - 1}\n"


def test_alias_bomb_is_refused_without_expanding_it():
    with pytest.raises(InputError, match=r"bomb.yaml: cannot parse YAML: aliases expand the document to .* alias bomb"):
        text_io.parse_mapping(billion_laughs(), "bomb.yaml")


def test_alias_bomb_in_opencv_yaml_is_refused():
    with pytest.raises(InputError, match="alias bomb"):
        parse_opencv_yaml("%YAML:1.0\n" + billion_laughs(), "cv.yml")


def test_a_few_merge_keys_are_fine():
    doc = ("defaults: &d {fx: 1000, fy: 1000, ox: 640, oy: 480}\n"
           "steps:\n" + "".join(f"  - {{<<: *d, zoom: {i}}}\n" for i in range(50)))
    data = text_io.parse_mapping(doc, "m.yaml")
    assert [s["zoom"] for s in data["steps"]] == list(range(50))
    assert data["steps"][7]["fx"] == 1000


def test_alias_limit_is_relative_to_the_document(monkeypatch):
    monkeypatch.setattr(text_io, "MAX_ALIAS_NODES", 10)
    doc = "a: &a [1, 2, 3, 4, 5, 6, 7, 8]\nb: [*a, *a, *a, *a]\n"  # expands 4 x 9 nodes beyond 2 x its own
    with pytest.raises(InputError, match="alias"):
        text_io.parse_mapping(doc, "m.yaml")
    monkeypatch.setattr(text_io, "MAX_ALIAS_NODES", 100)
    assert text_io.parse_mapping(doc, "m.yaml")["b"][3] == [1, 2, 3, 4, 5, 6, 7, 8]


def test_recursive_alias_is_refused():
    with pytest.raises(InputError, match="recursive alias"):
        text_io.parse_mapping("camera_matrix: &a [1, *a]\n", "r.yaml")


def test_deep_nesting_is_refused_not_a_recursion_error():
    with pytest.raises(InputError, match="nested too deeply"):
        text_io.parse_mapping("k: " + "[" * 20000 + "]" * 20000 + "\n", "deep.yaml")


def test_deep_json_nesting_is_refused():
    with pytest.raises(InputError, match="d.json"):
        text_io.parse_mapping('{"k": ' + "[" * 20000 + "]" * 20000 + "}", "d.json")


def test_python_tags_are_refused():
    with pytest.raises(InputError, match=r"t.yaml:1: cannot parse YAML/JSON: could not determine a constructor"):
        text_io.parse_mapping("k: !!python/object/apply:os.system ['echo hacked']\n", "t.yaml")


def test_document_size_cap(monkeypatch):
    monkeypatch.setattr(text_io, "MAX_YAML_BYTES", 1000)
    with pytest.raises(InputError, match=r"big.yaml: YAML/JSON document is 1.* KiB, larger than the 1000 bytes limit"):
        text_io.parse_mapping("k: [" + "1, " * 400 + "1]\n", "big.yaml")
    with pytest.raises(InputError, match="larger than"):
        parse_opencv_yaml("%YAML:1.0\nk: [" + "1, " * 400 + "1]\n", "cv.yml")
    assert text_io.parse_mapping("k: [1, 2]\n", "small.yaml") == {"k": [1, 2]}


def test_size_cap_counts_bytes_not_characters(monkeypatch):
    monkeypatch.setattr(text_io, "MAX_YAML_BYTES", 4000)
    doc = "k: '" + "\u00e9" * 1500 + "'\n"  # 1500 characters, 3000+ bytes: under the cap either way
    assert len(text_io.parse_mapping(doc, "u.yaml")["k"]) == 1500
    with pytest.raises(InputError, match="larger than"):
        text_io.parse_mapping("k: '" + "\u00e9" * 2500 + "'\n", "u.yaml")  # 2500 characters, 5000 bytes


def test_json_is_read_by_json_with_duplicate_keys_refused():
    assert text_io.parse_mapping('{"a": [1, 2], "b": {"c": null}}', "x.json") == {"a": [1, 2], "b": {"c": None}}
    with pytest.raises(InputError, match="x.json: cannot parse YAML/JSON: duplicate key 'a'"):
        text_io.parse_mapping('{"a": 1, "a": 2}', "x.json")
    assert text_io.parse_mapping("{a: 1, b: [2]}", "flow.yaml") == {"a": 1, "b": [2]}  # YAML flow style


def test_text_input_size_cap(tmp_path, monkeypatch):
    p = tmp_path / "pts.txt"
    p.write_text("1 2 3 4 5\n" * 100)
    monkeypatch.setattr(text_io, "MAX_TEXT_BYTES", 500)
    with pytest.raises(InputError, match=r"pts.txt: file is 1000 bytes, larger than the 500 bytes limit"):
        text_io.read_text(p)
