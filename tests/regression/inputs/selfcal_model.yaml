ptzcal_model: 1
camera_name: camera
image_width: 200
image_height: 150
ptz:
  pan:
    scale_deg_per_unit: 0.00999920260974749
    offset_deg: 0.0
    direction: 1
    standard_errors:
      scale_deg_per_unit: 1.8518857837364207e-05
  tilt:
    scale_deg_per_unit: 0.0099979151172299
    offset_deg: -0.022976975251236275
    direction: -1
    standard_errors:
      scale_deg_per_unit: 1.8958371791614365e-05
      offset_deg: 0.0356403574179772
  zoom:
  - zoom: 0.0
    fx: 175.04092431365683
    fy: 175.04092431365683
    ox: 99.49497064249958
    oy: 74.41356336761338
    skew: 0.0
    distortion:
      model: plumb_bob
      coefficients: [-0.08041390261411091, 0.0, 0.0, 0.0, 0.0]
    standard_errors:
      fx: 0.3228641023231183
      fy: 0.3228641023231183
      ox: 0.07171829770826149
      oy: 0.11720200790869612
      k1: 0.0012724767894578203
  - zoom: 1.0
    fx: 290.133346218396
    fy: 290.133346218396
    ox: 102.5144342798499
    oy: 72.4009542470052
    skew: 0.0
    distortion:
      model: plumb_bob
      coefficients: [-0.03405985201184553, 0.0, 0.0, 0.0, 0.0]
    standard_errors:
      fx: 0.5351357724302306
      fy: 0.5351357724302306
      ox: 0.11384106933417679
      oy: 0.18796180093233092
      k1: 0.0027839323946639446
reprojection_rms_px: 0.257079928244623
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
  created: '2026-12-16T21:42:39Z'
  ptzcal_version: 0.1.0
selfcal:
  method: joint robust fit of a sweep (docs/selfcal.md)
  readings_units: device
  pan_offset_gauge: 'fixed at 0 deg: a common pan offset is not observable from images'
  head_errors:
    tilt_axis_error_deg: 0.297074339366275
    tilt_axis_error_deg_se: 0.011722286705706922
    base_roll_deg: -0.2026381215201618
    base_roll_deg_se: 0.010502496112702214
    note: applied by center, predict and the world commands
  frames: 12
  pairs: 54
  pairs_rejected: 0
  matches: 3493
  inliers: 3488
  rms_px: 0.257079928244623
  noise_px: 0.12391874072590774
  distortion: 'k1 (polynomial in zoom); k2 = 0: the data do not support it (Wald F = 0.157 on 2 dof, p = 0.85 >= 0.01)'
  distortion_by_zoom:
  - zoom: 0.0
    field_of_view_deg: 71.06268300334995
    k1: -0.08041390261411091
    k1_se: 0.0012724767894578203
    seen: true
  - zoom: 1.0
    field_of_view_deg: 46.61627108794609
    k1: -0.03405985201184553
    k1_se: 0.0027839323946639446
    seen: true
  pixels: square (fx = fy)
  standard_errors:
    method: pixel noise on the detections (shared between pairs) plus the model error the residuals show, clustered by scene
      point (docs/selfcal.md)
    scene_points: 438
    largest_widening: 1.0408558076040366
    widest: ox[0]
