"""Camera files as text, written the way other tools write them (one home for the test suites that need them)."""

from __future__ import annotations


def ros_camera_info(width: int, height: int, name: str, camera_matrix: str, distortion: str, projection: str) -> str:
    """A ROS ``camera_info`` YAML as camera_calibration_parsers writes it (plumb_bob, identity rectification);
    the ``data`` lists are given as text, so that a test can write a malformed one."""
    return f"""image_width: {width}
image_height: {height}
camera_name: {name}
camera_matrix:
  rows: 3
  cols: 3
  data: [{camera_matrix}]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [{distortion}]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [{projection}]
"""
