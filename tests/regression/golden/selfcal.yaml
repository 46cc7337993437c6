# golden output of: ptzcal selfcal frame_00.png frame_01.png frame_02.png frame_03.png frame_04.png frame_05.png frame_06.png frame_07.png frame_08.png frame_09.png frame_10.png frame_11.png --readings selfcal_readings.txt -o selfcal_model.yaml --holdout 0 --window 12 --max-features 800
# regenerate with: python -m tests.regression.regenerate --only selfcal
exit_code: 0
stdout:
  method: joint robust fit of a sweep (docs/selfcal.md)
  readings_units: device
  pan_offset_gauge: 'fixed at 0 deg: a common pan offset is not observable from images'
  head_errors: {tilt_axis_error_deg: 0.2829724149280444, tilt_axis_error_deg_se: 0.01730062720433741, base_roll_deg: -0.18224321069490368,
    base_roll_deg_se: 0.01551789272288689, note: 'applied by center, predict and the world commands'}
  frames: 12
  pairs: 42
  pairs_rejected: 0
  matches: 2287
  inliers: 2285
  rms_px: 0.3333764674532626
  noise_px: 0.16134996120144549
  distortion: 'k1 (polynomial in zoom); k2 = 0: the data do not support it (Wald F = 0.21 on 2 dof, p = 0.81 >= 0.01)'
  distortion_by_zoom:
  - {zoom: 0.0, field_of_view_deg: 71.15560620501483, k1: -0.08024308227473102, k1_se: 0.0020000567894021787, seen: true}
  - {zoom: 1.0, field_of_view_deg: 46.69489254405237, k1: -0.03572639092891567, k1_se: 0.003878598304580881, seen: true}
  pixels: square (fx = fy)
  standard_errors: {method: 'pixel noise on the detections (shared between pairs) plus the model error the residuals show,
      clustered by scene point (docs/selfcal.md)', scene_points: 376, largest_widening: 1.0000000000000604, widest: 'log_focal[0]'}
