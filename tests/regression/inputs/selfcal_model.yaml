ptzcal_model: 1
camera_name: camera
image_width: 200
image_height: 150
ptz:
  pan:
    scale_deg_per_unit: 0.010019857577644554
    offset_deg: 0.0
    direction: 1
    standard_errors:
      scale_deg_per_unit: 1.8643967803650874e-05
  tilt:
    scale_deg_per_unit: 0.0100167830386524
    offset_deg: -0.07583927174691997
    direction: -1
    standard_errors:
      scale_deg_per_unit: 1.9111111094134076e-05
      offset_deg: 0.03322311449946904
  zoom:
  - zoom: 0.0
    fx: 174.7411358107066
    fy: 174.7411358107066
    ox: 99.42443171340881
    oy: 74.75586900294402
    skew: 0.0
    distortion:
      model: plumb_bob
      coefficients: [-0.08024308227473112, 0.0, 0.0, 0.0, 0.0]
    standard_errors:
      fx: 0.3259262436754665
      fy: 0.3259262436754665
      ox: 0.060405394569063416
      oy: 0.09345262892811596
      k1: 0.0011558573872657856
  - zoom: 1.0
    fx: 289.5864206129431
    fy: 289.5864206129431
    ox: 102.34812478854957
    oy: 72.91957226534812
    skew: 0.0
    distortion:
      model: plumb_bob
      coefficients: [-0.03572639092891568, 0.0, 0.0, 0.0, 0.0]
    standard_errors:
      fx: 0.5385142138073254
      fy: 0.5385142138073254
      ox: 0.09720192372919714
      oy: 0.1524674906630657
      k1: 0.0023402020379017473
reprojection_rms_px: 0.33337646745326244
provenance:
  command: ptzcal selfcal
  inputs:
  - frame_00.png
  - frame_01.png
  - frame_02.png
  - frame_03.png
  - frame_04.png
  - frame_05.png
  - frame_06.png
  - frame_07.png
  - frame_08.png
  - frame_09.png
  - frame_10.png
  - frame_11.png
  - selfcal_readings.txt
  created: '2026-12-16T18:27:46Z'
  ptzcal_version: 0.1.0
selfcal:
  method: joint robust fit of a sweep (docs/selfcal.md)
  readings_units: device
  pan_offset_gauge: 'fixed at 0 deg: a common pan offset is not observable from images'
  head_errors:
    tilt_axis_error_deg: 0.2829724149280452
    tilt_axis_error_deg_se: 0.009567880305157804
    base_roll_deg: -0.18224321069490465
    base_roll_deg_se: 0.008434831067333849
    note: 'informational: center and predict model the ideal head'
  frames: 12
  pairs: 42
  pairs_rejected: 0
  matches: 2287
  inliers: 2285
  rms_px: 0.33337646745326244
  noise_px: 0.1613499612014454
  distortion: k1 (polynomial in zoom)
