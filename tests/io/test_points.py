"""ptzcal.io.points: reading estimate's correspondences (rows X Y Z u v, YAML/JSON, --world + --image)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ptzcal.errors import InputError
from ptzcal.io.points import format_points_table, parse_correspondences, read_correspondences

WORLD = np.array([[0.0, 0, 1], [1, 0, 1], [0, 1, 2]])
IMAGE = np.array([[10.0, 20], [30, 40], [50, 60.5]])


def test_table_round_trip_with_header(tmp_path):
    p = tmp_path / "pts.txt"
    p.write_text(format_points_table(WORLD, IMAGE))
    assert p.read_text().splitlines()[0] == "X Y Z u v"
    world, image, src = read_correspondences(str(p))
    np.testing.assert_array_equal(world, WORLD)
    np.testing.assert_array_equal(image, IMAGE)
    assert src == str(p)


def test_commas_comments_and_no_header():
    text = "# a rig\n0,0,1, 10,20\n1 0 1 30 40  # second\n\n0, 1, 2, 50, 60.5\n"
    world, image, _ = parse_correspondences(text, "x.csv")
    np.testing.assert_array_equal(world, WORLD)
    np.testing.assert_array_equal(image, IMAGE)


@pytest.mark.parametrize("dump", [json.dumps, None])
def test_structured(dump):
    data = {"world": WORLD.tolist(), "image": IMAGE.tolist()}
    if dump is None:
        import yaml

        text = yaml.safe_dump(data)
    else:
        text = dump(data)
    world, image, _ = parse_correspondences(text, "pts.yaml")
    np.testing.assert_array_equal(world, WORLD)
    np.testing.assert_array_equal(image, IMAGE)


def test_two_files_and_mismatch(tmp_path):
    w, i = tmp_path / "w.txt", tmp_path / "i.txt"
    np.savetxt(w, WORLD)
    np.savetxt(i, IMAGE)
    world, image, src = read_correspondences(world_path=str(w), image_path=str(i))
    np.testing.assert_array_equal(world, WORLD)
    assert src == f"{w} + {i}"
    np.savetxt(i, IMAGE[:2])
    with pytest.raises(InputError) as e:
        read_correspondences(world_path=str(w), image_path=str(i))
    assert "w.txt has 3 world points" in str(e.value) and "i.txt has 2 image points" in str(e.value)


def test_stdin(monkeypatch):
    import io
    import sys

    monkeypatch.setattr(sys, "stdin", io.StringIO(format_points_table(WORLD, IMAGE)))
    world, _, src = read_correspondences("-")
    assert src == "<stdin>" and world.shape == (3, 3)


@pytest.mark.parametrize("text, match", [
    ("0 0 1 10\n", "expected 5 columns, got 4"),
    ("X Y Z u v\n0 0 1 10 20\n0 0 x 1 2\n", "not a number: 'x'"),
    ("# nothing\n", "no numeric rows"),
    ("world: [[0, 0, 1]]\n", "key 'image': missing key"),
    ("world: [[0, 0]]\nimage: [[1, 2]]\n", r"key 'world': must have shape \(N, 3\)"),
    ("world: [[0, 0, 1], [1, 1, 1]]\nimage: [[1, 2]]\n", "'world' has 2 points but 'image' has 1"),
    ("world: [[0, 0, .nan]]\nimage: [[1, 2]]\n", "non-finite"),
])
def test_bad_files_name_the_file(text, match):
    with pytest.raises(InputError, match=match) as e:
        parse_correspondences(text, "bad.txt")
    assert str(e.value).startswith("bad.txt")


def test_argument_combinations(tmp_path):
    with pytest.raises(InputError, match="no input"):
        read_correspondences()
    with pytest.raises(InputError, match="not both"):
        read_correspondences("a.txt", world_path="w.txt")
    with pytest.raises(InputError, match="file not found"):
        read_correspondences(str(tmp_path / "missing.txt"))
