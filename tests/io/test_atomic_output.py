"""ptzcal.io.atomic: permissions of the written file, unwritable targets, nothing left behind."""

from __future__ import annotations

import os
import stat

import pytest

from ptzcal.errors import InputError
from ptzcal.io import atomic
from ptzcal.io.atomic import write_text


def _mode(p):
    return stat.S_IMODE(os.stat(p).st_mode)


def test_new_file_gets_the_umask_permissions_not_0600(tmp_path):
    old = os.umask(0o022)
    try:
        write_text(tmp_path / "camera_info.yaml", "a: 1\n")
    finally:
        os.umask(old)
    assert _mode(tmp_path / "camera_info.yaml") == 0o644  # readable by another user (a ROS node, a web server)


def test_replaced_file_keeps_its_permissions(tmp_path):
    p = tmp_path / "model.yaml"
    p.write_text("old\n")
    os.chmod(p, 0o640)
    write_text(p, "new\n")
    assert p.read_text() == "new\n" and _mode(p) == 0o640


def test_unwritable_folder_is_an_input_error_and_leaves_nothing(tmp_path, monkeypatch):
    def refuse(*args, **kw):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(atomic.tempfile, "mkstemp", refuse)
    with pytest.raises(InputError, match=r"cannot write .*out\.yaml: Permission denied"):
        write_text(tmp_path / "out.yaml", "a: 1\n")
    assert list(tmp_path.iterdir()) == []


def test_failed_rename_is_an_input_error_and_removes_the_temporary(tmp_path):
    target = tmp_path / "taken"
    target.mkdir()  # a folder where the file should go
    (target / "x").write_text("")  # not empty: cannot be replaced by a file
    with pytest.raises(InputError, match="cannot write"):
        write_text(target, "a: 1\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"]
