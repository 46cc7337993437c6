ptzcal_model: 1
camera_name: camera
image_width: 200
image_height: 150
ptz:
  pan:
    scale_deg_per_unit: 0.010019858195554183
    offset_deg: 0.0
    direction: 1
    standard_errors:
      scale_deg_per_unit: 1.864407295067186e-05
  tilt:
    scale_deg_per_unit: 0.010016783666460145
    offset_deg: -0.07583831308828468
    direction: -1
    standard_errors:
      scale_deg_per_unit: 1.911128479103215e-05
      offset_deg: 0.033223182305846574
  zoom:
  - zoom: 0.0
    fx: 174.74112535516306
    fy: 174.74112535516306
    ox: 99.42443076429079
    oy: 74.75586682998339
    skew: 0.0
    distortion:
      model: plumb_bob
      coefficients: [-0.08024311125531411, 0.0, 0.0, 0.0, 0.0]
    standard_errors:
      fx: 0.3259294975399999
      fy: 0.3259294975399999
      ox: 0.06040537960470722
      oy: 0.09345256519444327
      k1: 0.0011558613289517669
  - zoom: 1.0
    fx: 289.58640288477807
    fy: 289.58640288477807
    ox: 102.34812325258834
    oy: 72.91956871450907
    skew: 0.0
    distortion:
      model: plumb_bob
      coefficients: [-0.03572641810106155, 0.0, 0.0, 0.0, 0.0]
    standard_errors:
      fx: 0.538519623749777
      fy: 0.538519623749777
      ox: 0.09720189611212532
      oy: 0.15246738961578396
      k1: 0.00234020517471239
reprojection_rms_px: 0.333376467453363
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
  created: '2026-12-16T16:26:52Z'
  ptzcal_version: 0.1.0
selfcal:
  method: joint robust fit of a sweep (docs/selfcal.md)
  readings_units: device
  pan_offset_gauge: 'fixed at 0 deg: a common pan offset is not observable from images'
  head_errors:
    tilt_axis_error_deg: 0.28297240992204553
    tilt_axis_error_deg_se: 0.00956788041724299
    base_roll_deg: -0.1822431876269019
    base_roll_deg_se: 0.008434831062181746
    note: 'informational: center and predict model the ideal head'
  frames: 12
  pairs: 42
  pairs_rejected: 0
  matches: 2287
  inliers: 2285
  rms_px: 0.333376467453363
  noise_px: 0.1613499612156366
  distortion: k1 (polynomial in zoom)
