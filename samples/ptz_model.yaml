ptzcal_model: 1
camera_name: sample-ptz
image_width: 1280
image_height: 720
intrinsics:
  fx: 1436.0
  fy: 1436.0
  ox: 639.5
  oy: 359.5
  skew: 0.0
distortion:
  model: plumb_bob
  coefficients: [-0.12, 0.05, 0.0, 0.0, 0.0]
ptz:
  pan:
    scale_deg_per_unit: 170.0
    offset_deg: 0.0
    direction: 1
    range: [-1.0, 1.0]
  tilt:
    scale_deg_per_unit: 45.0
    offset_deg: -45.0
    direction: 1
    range: [-1.0, 1.0]
  zoom:
  - zoom: 0.0
    fx: 1436.0
    fy: 1436.0
    ox: 639.5
    oy: 359.5
    skew: 0.0
    distortion:
      model: plumb_bob
      coefficients: [-0.12, 0.05, 0.0, 0.0, 0.0]
  - zoom: 0.25
    fx: 1870.84
    fy: 1870.84
    ox: 640.0
    oy: 359.25
    skew: 0.0
    distortion:
      model: plumb_bob
      coefficients: [-0.09, 0.0375, 0.0, 0.0, 0.0]
  - zoom: 0.5
    fx: 2437.36
    fy: 2437.36
    ox: 640.5
    oy: 359.0
    skew: 0.0
    distortion:
      model: plumb_bob
      coefficients: [-0.06, 0.025, 0.0, 0.0, 0.0]
  - zoom: 0.75
    fx: 3175.43
    fy: 3175.43
    ox: 641.0
    oy: 358.75
    skew: 0.0
    distortion:
      model: plumb_bob
      coefficients: [-0.03, 0.0125, 0.0, 0.0, 0.0]
  - zoom: 1.0
    fx: 4137.0
    fy: 4137.0
    ox: 641.5
    oy: 358.5
    skew: 0.0
    distortion:
      model: plumb_bob
      coefficients: [0.0, 0.0, 0.0, 0.0, 0.0]
standard_errors:
  fx: 0.8
  fy: 0.8
  ox: 0.6
  oy: 0.5
reprojection_rms_px: 0.35
provenance:
  command: hand-written sample (focal range of ../shared/data/ptz-basketball)
  inputs: []
  created: '2024-01-01T00:00:00Z'
  ptzcal_version: 0.1.0
