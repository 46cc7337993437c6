ptzcal_model: 1
camera_name: regression
image_width: 1280
image_height: 960
intrinsics:
  fx: 1001.4090886722814
  fy: 1001.1307318361173
  ox: 616.5283585472698
  oy: 476.3495314048199
  skew: 0.0
distortion:
  model: none
  coefficients: []
ptz:
  zoom:
  - zoom: 0.0
    fx: 1001.4090886722814
    fy: 1001.1307318361173
    ox: 616.5283585472698
    oy: 476.3495314048199
    skew: 0.0
    distortion:
      model: none
      coefficients: []
  - zoom: 1.0
    fx: 1499.4233171561607
    fy: 1499.4233171561607
    ox: 319.5
    oy: 239.5
    skew: 0.0
    provenance:
      from: pan_matches_result.yaml
    standard_errors:
      pan_deg: 0.09286656400815749
      tilt_deg: 0.03107010902365333
      focal_px: 23.551477445459078
provenance:
  command: ptzcal model init
  inputs:
  - camera.yaml
  created: '2026-12-13T19:00:07Z'
  ptzcal_version: 0.1.0
