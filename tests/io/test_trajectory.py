"""The trajectory CSV writer (ptzcal.io.trajectory): columns, units and the wrap of pan, reread."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.geometry.kinematics import plan_move
from ptzcal.io.trajectory import TRAJECTORY_COLUMNS, write_trajectory_csv


def test_trajectory_csv_rereads_in_degrees(tmp_path):
    # 170 -> -170 deg the short way (+20 through 180): pan is written wrapped to (-180, 180]
    tr = plan_move((np.radians(170), 0.1), (np.radians(-170), 0.0), 1.0, 1.0, 0.01)
    track = np.column_stack([np.arange(len(tr.t)), -np.arange(len(tr.t))]).astype(float)
    path = tmp_path / "move.csv"
    write_trajectory_csv(path, tr, track)
    lines = path.read_text().splitlines()
    assert lines[0] == ",".join(TRAJECTORY_COLUMNS)
    a = np.loadtxt(path, delimiter=",", skiprows=1)
    assert a.shape == (len(tr.t), len(TRAJECTORY_COLUMNS))
    np.testing.assert_allclose(a[:, 0], tr.t, rtol=1e-9)
    assert np.all((a[:, 1] > -180) & (a[:, 1] <= 180))
    np.testing.assert_allclose(a[-1, 1], -170.0, atol=1e-7)
    np.testing.assert_allclose(a[:, 2], np.degrees(tr.tilt), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a[:, 3], np.degrees(tr.pan_rate), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a[:, 5:7], track)
    np.testing.assert_allclose(a[:, 7:9], tr.inputs, atol=1e-9)


def test_recorded_tilts_beyond_straight_up_or_down_are_refused(tmp_path):
    from ptzcal.errors import InputError
    from ptzcal.io.trajectory import read_trajectory

    path = tmp_path / "seq.txt"
    path.write_text("a.jpg 0.5 -11.4 1919.1\nb.jpg 0.6 -90 1919.1\nc.jpg 0.7 -95.5 1900\n")
    with pytest.raises(InputError, match=r"seq\.txt:3: .*a tilt is at most straight up or down"):
        read_trajectory(path)
    path.write_text("a.jpg 720.5 -11.4 1919.1\nb.jpg 0.6 90 1919.1\n")  # pans may turn; tilt 90 is straight up
    assert read_trajectory(path)[1].tolist() == [-11.4, 90.0]
