"""The mount block of camera files (ptzcal.io.mount_file, read through io.camera_files)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from ptzcal.errors import InputError
from ptzcal.geometry.world import Mount
from ptzcal.io.camera_files import dumps_opencv, dumps_ptzcal, load_model, model_from_mapping

BASE = {"intrinsics": {"fx": 1000.0, "fy": 1000.0, "ox": 640.0, "oy": 360.0}, "image_width": 1280,
        "image_height": 720}
MOUNT = {"position": [1.0, 2.0, 3.0], "orientation": {"heading_deg": 30.0, "elevation_deg": 1.0, "roll_deg": -2.0}}


def test_mount_round_trips_through_a_model_file(tmp_path):
    cov = np.diag([1e-4, 2e-4, 3e-4, 1e-7, 2e-7, 3e-7])
    m = model_from_mapping({**BASE, "mount": MOUNT}, "a.yaml")
    m = m.replace(mount=Mount(position=m.mount.position, world_from_base=m.mount.world_from_base, covariance=cov,
                              rms_px=0.4, origin=(48.0, 11.0, 500.0)))
    path = tmp_path / "m.yaml"
    path.write_text(dumps_ptzcal(m))
    back = load_model(path).mount
    assert np.allclose(back.position, [1, 2, 3]) and np.allclose(back.world_from_base, m.mount.world_from_base)
    assert np.allclose(back.covariance, cov, rtol=1e-12) and back.rms_px == 0.4 and back.origin == (48.0, 11.0, 500.0)
    data = yaml.safe_load(path.read_text())["mount"]
    assert np.isclose(data["orientation"]["heading_deg"], 30.0) and np.isclose(data["standard_errors"]["x_m"], 0.01)


def test_mount_in_an_opencv_file_is_read():
    m = model_from_mapping({"camera_matrix": {"rows": 3, "cols": 3, "data": [1000, 0, 640, 0, 1000, 360, 0, 0, 1]},
                            "mount": MOUNT}, "cv.yaml")
    assert m.mount is not None and np.allclose(m.mount.position, [1, 2, 3])


def test_opencv_export_warns_that_the_mount_is_not_written():
    m = model_from_mapping({**BASE, "mount": MOUNT}, "a.yaml")
    with pytest.warns(UserWarning, match="mount"):
        dumps_opencv(m)


@pytest.mark.parametrize("mount, match", [
    ("here", "must be a mapping"),
    ({"orientation": MOUNT["orientation"]}, "missing position"),
    ({"position": [1, 2]}, "list of 3 numbers"),
    ({"position": [1, 2, "x"], "orientation": MOUNT["orientation"]}, r"position\[2\]"),
    ({"position": [1, 2, 3]}, "missing orientation"),
    ({"position": [1, 2, 3], "orientation": {"heading_deg": 1}}, "missing elevation_deg, roll_deg"),
    ({**MOUNT, "colour": "red"}, "unknown key 'colour'"),
    ({**MOUNT, "orientation": {**MOUNT["orientation"], "yaw": 1}}, "unknown key 'yaw'"),
    ({**MOUNT, "world_from_base": np.eye(3).tolist()}, "disagree"),
    ({"position": [1, 2, 3], "world_from_base": np.diag([1, 1, -1.0]).tolist()}, "proper rotation"),
    ({**MOUNT, "covariance": [[1.0]]}, "6x6"),
    ({**MOUNT, "covariance": (-np.eye(6)).tolist()}, "positive semi-definite"),
    ({**MOUNT, "origin": {"latitude_deg": 95, "longitude_deg": 0, "height_m": 0}}, "latitude"),
    ({**MOUNT, "rms_px": -1}, ">= 0"),
    ({**MOUNT, "standard_errors": {"x_m": -1}}, ">= 0"),
    ({**MOUNT, "inliers": 2.5}, "count"),
])
def test_malformed_mount_is_refused_naming_the_key(mount, match):
    with pytest.raises(InputError, match=match) as err:
        model_from_mapping({**BASE, "mount": mount}, "cam.yaml")
    assert "cam.yaml" in str(err.value) and "mount" in str(err.value)
