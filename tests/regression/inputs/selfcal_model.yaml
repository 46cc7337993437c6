ptzcal_model: 1
camera_name: camera
image_width: 200
image_height: 150
ptz:
  pan:
    scale_deg_per_unit: 0.010019857577644552
    offset_deg: 0.0
    direction: 1
    standard_errors:
      scale_deg_per_unit: 2.8552269836452577e-05
  tilt:
    scale_deg_per_unit: 0.0100167830386524
    offset_deg: -0.07583927174692184
    direction: -1
    standard_errors:
      scale_deg_per_unit: 2.9052886331337286e-05
      offset_deg: 0.05165148873622918
  zoom:
  - zoom: 0.0
    fx: 174.7411358107066
    fy: 174.7411358107066
    ox: 99.42443171340882
    oy: 74.75586900294404
    skew: 0.0
    distortion:
      model: plumb_bob
      coefficients: [-0.08024308227473102, 0.0, 0.0, 0.0, 0.0]
    standard_errors:
      fx: 0.49338394129660224
      fy: 0.49338394129660224
      ox: 0.1036697534242171
      oy: 0.1671753479619035
      k1: 0.0020000567894021787
  - zoom: 1.0
    fx: 289.5864206129433
    fy: 289.5864206129433
    ox: 102.34812478854958
    oy: 72.91957226534814
    skew: 0.0
    distortion:
      model: plumb_bob
      coefficients: [-0.03572639092891567, 0.0, 0.0, 0.0, 0.0]
    standard_errors:
      fx: 0.81884116238835
      fy: 0.81884116238835
      ox: 0.1646614689866847
      oy: 0.2712489181881561
      k1: 0.003878598304580881
reprojection_rms_px: 0.3333764674532626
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
  created: '2026-12-16T21:13:00Z'
  ptzcal_version: 0.1.0
selfcal:
  method: joint robust fit of a sweep (docs/selfcal.md)
  readings_units: device
  pan_offset_gauge: 'fixed at 0 deg: a common pan offset is not observable from images'
  head_errors:
    tilt_axis_error_deg: 0.2829724149280444
    tilt_axis_error_deg_se: 0.01730062720433741
    base_roll_deg: -0.18224321069490368
    base_roll_deg_se: 0.01551789272288689
    note: applied by center, predict and the world commands
  frames: 12
  pairs: 42
  pairs_rejected: 0
  matches: 2287
  inliers: 2285
  rms_px: 0.3333764674532626
  noise_px: 0.16134996120144549
  distortion: 'k1 (polynomial in zoom); k2 = 0: the data do not support it (Wald F = 0.21 on 2 dof, p = 0.81 >= 0.01)'
  distortion_by_zoom:
  - zoom: 0.0
    field_of_view_deg: 71.15560620501483
    k1: -0.08024308227473102
    k1_se: 0.0020000567894021787
    seen: true
  - zoom: 1.0
    field_of_view_deg: 46.69489254405237
    k1: -0.03572639092891567
    k1_se: 0.003878598304580881
    seen: true
  pixels: square (fx = fy)
  standard_errors:
    method: pixel noise on the detections (shared between pairs) plus the model error the residuals show, clustered by scene
      point (docs/selfcal.md)
    scene_points: 376
    largest_widening: 1.0000000000000604
    widest: log_focal[0]
