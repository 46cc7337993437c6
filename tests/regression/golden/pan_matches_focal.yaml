# golden output of: ptzcal pan --matches sweep_02_03.txt --image-size 640x480 --tilt -4
# regenerate with: python -m tests.regression.regenerate --only pan_matches_focal
exit_code: 0
stdout:
  pan_deg: 6.005365380033656
  tilt_deg: 2.0045311095501015
  focal_px: 1499.4233171561607
  focal_estimated: true
  model: pan-tilt
  first_tilt_deg: -4.0
  matches: 60
  inliers: 60
  rms_px: 0.5588338990069456
  homography_rms_px: 0.5505254697673818
  pure_rotation: true
  standard_errors: {pan_deg: 0.09286656400815749, tilt_deg: 0.03107010902365333, focal_px: 23.551477445459078}
  standard_error_factor: 1.0
  inlier_coverage: {cells_fraction: 0.53125, hull_fraction: 0.5735642017479659}
  intrinsics: {fx: 1499.4233171561607, fy: 1499.4233171561607, ox: 319.5, oy: 239.5, skew: 0.0}
