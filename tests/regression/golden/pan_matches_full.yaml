# golden output of: ptzcal pan --matches sweep_00_01.txt --intrinsics sweep_model.yaml --zoom 0 --model full --tilt -8
# regenerate with: python -m tests.regression.regenerate --only pan_matches_full
exit_code: 0
stdout:
  pan_deg: 5.990529049816852
  tilt_deg: 1.99358250464536
  roll_deg: 0.001751297297852569
  focal_px: 500.0
  focal_estimated: false
  model: full
  first_tilt_deg: -8.0
  matches: 60
  inliers: 60
  rms_px: 0.6116081656664681
  homography_rms_px: 0.6010369953996634
  pure_rotation: true
  standard_errors: {pan_deg: 0.005780372991126339, tilt_deg: 0.006089084214602195, roll_deg: 0.015034977421544587}
  standard_error_factor: 1.0
  inlier_coverage: {cells_fraction: 0.5625, hull_fraction: 0.688802807041489}
  intrinsics: {fx: 500.0, fy: 500.0, ox: 319.5, oy: 239.5, skew: 0.0}
