# golden output of: ptzcal pan pair_view1.png pair.png
# regenerate with: python -m tests.regression.regenerate --only pan_images_focal
exit_code: 0
stdout:
  pan_deg: 3.999766854008237
  tilt_deg: 1.4999289673339622
  focal_px: 259.9913453905734
  focal_estimated: true
  model: pan-tilt
  first_tilt_deg: 0.0
  matches: 101
  inliers: 101
  rms_px: 0.04027190813525596
  homography_rms_px: 0.03995447051820478
  pure_rotation: true
  standard_errors: {pan_deg: 0.008592051515510218, tilt_deg: 0.0034536306074282944, focal_px: 0.606311368756251}
  standard_error_factor: 1.0480466357260683
  inlier_coverage: {cells_fraction: 0.625, hull_fraction: 0.5124305555555555}
  intrinsics: {fx: 259.9913453905734, fy: 259.9913453905734, ox: 119.5, oy: 89.5, skew: 0.0}
  image_width: 240
  image_height: 180
  features: lk
