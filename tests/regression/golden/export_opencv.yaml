# golden output of: ptzcal export sweep_model.yaml --format opencv --zoom 0.5
# regenerate with: python -m tests.regression.regenerate --only export_opencv
exit_code: 0
stdout:
  text:
  - ['%YAML:1.0']
  - ['---']
  - ['image_width:', '640']
  - ['image_height:', '480']
  - ['camera_name:', '"synthetic-ptz"']
  - ['zoom:', '5.0000000000000000e-01']
  - ['camera_matrix:', '!!opencv-matrix']
  - ['rows:', '3']
  - ['cols:', '3']
  - ['dt:', d]
  - ['data:', '[', '8.6602540378443859e+02,', '0.0000000000000000e+00,', '3.2100000000000000e+02,', '0.0000000000000000e+00,',
    '8.6602540378443859e+02,', '2.3850000000000000e+02,', '0.0000000000000000e+00,', '0.0000000000000000e+00,', '1.0000000000000000e+00',
    ']']
  - ['distortion_coefficients:', '!!opencv-matrix']
  - ['rows:', '5']
  - ['cols:', '1']
  - ['dt:', d]
  - ['data:', '[', '0.0000000000000000e+00,', '0.0000000000000000e+00,', '0.0000000000000000e+00,', '0.0000000000000000e+00,',
    '0.0000000000000000e+00', ']']
