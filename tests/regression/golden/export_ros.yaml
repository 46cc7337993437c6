# golden output of: ptzcal export camera.yaml --format ros
# regenerate with: python -m tests.regression.regenerate --only export_ros
exit_code: 0
stdout:
  image_width: 1280
  image_height: 960
  camera_name: camera
  camera_matrix:
    rows: 3
    cols: 3
    data: [1001.4090886722814, 0.0, 616.5283585472698, 0.0, 1001.1307318361173, 476.3495314048199, 0.0, 0.0, 1.0]
  distortion_model: plumb_bob
  distortion_coefficients:
    rows: 1
    cols: 5
    data: [0.0, 0.0, 0.0, 0.0, 0.0]
  rectification_matrix:
    rows: 3
    cols: 3
    data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
  projection_matrix:
    rows: 3
    cols: 4
    data: [1001.4090886722814, 0.0, 616.5283585472698, 0.0, 0.0, 1001.1307318361173, 476.3495314048199, 0.0, 0.0, 0.0, 1.0,
      0.0]
