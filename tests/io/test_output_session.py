"""Output sessions: staged writes renamed only on success; inputs never overwritten."""

from __future__ import annotations

import os

import pytest

from ptzcal.errors import InputError
from ptzcal.io import atomic
from ptzcal.io.text import read_text


def listing(folder):
    return sorted(os.listdir(folder))


def test_writes_are_staged_until_the_session_succeeds(tmp_path):
    with atomic.output_session():
        atomic.write_text(tmp_path / "a.yaml", "a: 1\n")
        atomic.write_bytes(tmp_path / "b.png", b"png")
        assert not (tmp_path / "a.yaml").exists()  # staged only: a hidden temporary file
        assert all(n.startswith(".") for n in listing(tmp_path))
    assert listing(tmp_path) == ["a.yaml", "b.png"]
    assert (tmp_path / "a.yaml").read_text() == "a: 1\n"


@pytest.mark.parametrize("exc", [InputError("bad"), KeyboardInterrupt(), SystemExit(143)])
def test_a_failed_session_leaves_no_file_and_keeps_old_ones(tmp_path, exc):
    (tmp_path / "a.yaml").write_text("old\n")
    with pytest.raises(type(exc)), atomic.output_session():
        atomic.write_text(tmp_path / "a.yaml", "new\n")
        atomic.write_text(tmp_path / "b.yaml", "new\n")
        raise exc
    assert listing(tmp_path) == ["a.yaml"]
    assert (tmp_path / "a.yaml").read_text() == "old\n"


def test_two_outputs_with_one_name_are_refused(tmp_path):
    """``pan --draw same.png -o same.png``: one of the two would be lost (issue 12); nothing is written."""
    with pytest.raises(InputError, match=r"two outputs of this command are named .*a\.yaml"), \
            atomic.output_session():
        atomic.write_text(tmp_path / "a.yaml", "first\n")
        atomic.write_text(tmp_path / "./a.yaml", "second\n")
    assert listing(tmp_path) == []


def test_an_input_is_never_overwritten(tmp_path):
    src = tmp_path / "rig.txt"
    src.write_text("1 2 3 4 5\n")
    link = tmp_path / "alias.txt"
    os.link(src, link)  # the same file under another name is the same input
    with pytest.raises(InputError, match="refusing to overwrite .*alias.txt: it is an input"), \
            atomic.output_session():
        read_text(src)
        atomic.write_text(link, "x\n")
    assert src.read_text() == "1 2 3 4 5\n"


def test_the_edited_file_may_be_rewritten_in_place_but_no_other_input(tmp_path):
    model, other = tmp_path / "m.yaml", tmp_path / "r.yaml"
    model.write_text("m\n")
    other.write_text("r\n")
    with atomic.output_session():
        read_text(model)
        read_text(other)
        atomic.write_text(model, "m2\n", edits=model)
        with pytest.raises(InputError, match="refusing to overwrite"):
            atomic.write_text(other, "r2\n", edits=model)
    assert model.read_text() == "m2\n" and other.read_text() == "r\n"


def test_commit_staged_keeps_outputs_of_a_command_that_then_fails(tmp_path):
    with pytest.raises(InputError), atomic.output_session():
        atomic.write_text(tmp_path / "table.csv", "u,v\n")
        atomic.commit_staged()
        raise InputError("2 targets out of range")
    assert listing(tmp_path) == ["table.csv"]


def test_outside_a_session_writes_are_immediate_and_inputs_untracked(tmp_path):
    src = tmp_path / "a.txt"
    src.write_text("x\n")
    read_text(src)
    atomic.write_text(src, "y\n")  # a library caller may rewrite its own file
    assert src.read_text() == "y\n"


def test_missing_folder_and_folder_target(tmp_path):
    with pytest.raises(InputError, match="folder .*nope does not exist"):
        atomic.write_text(tmp_path / "nope" / "a.yaml", "x\n")
    with pytest.raises(InputError, match="it is a folder"):
        atomic.write_text(tmp_path, "x\n")


def test_a_symlink_is_followed_and_kept(tmp_path):
    real = tmp_path / "real.yaml"
    real.write_text("old\n")
    link = tmp_path / "link.yaml"
    link.symlink_to(real)
    with atomic.output_session():
        atomic.write_text(link, "new\n")
    assert link.is_symlink() and real.read_text() == "new\n"


def test_a_device_is_written_not_replaced():
    with atomic.output_session():
        atomic.write_text("/dev/null", "discarded\n")
    assert not os.path.isfile("/dev/null") and os.path.exists("/dev/null")
