# golden output of: ptzcal pan --matches sweep_00_01.txt --intrinsics sweep_model.yaml --zoom 0 --tilt -8
# regenerate with: python -m tests.regression.regenerate --only pan_matches_known_k
exit_code: 0
stdout:
  pan_deg: 5.990493563413496
  tilt_deg: 1.9935646920498722
  focal_px: 500.0
  focal_estimated: false
  model: pan-tilt
  first_tilt_deg: -8.0
  matches: 60
  inliers: 60
  rms_px: 0.6116437346933871
  homography_rms_px: 0.6010369953996634
  pure_rotation: true
  standard_errors: {pan_deg: 0.005748219903710299, tilt_deg: 0.006061731183487718}
  standard_error_factor: 1.0
  inlier_coverage: {cells_fraction: 0.5625, hull_fraction: 0.688802807041489}
  intrinsics: {fx: 500.0, fy: 500.0, ox: 319.5, oy: 239.5, skew: 0.0}
