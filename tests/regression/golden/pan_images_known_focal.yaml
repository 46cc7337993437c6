# golden output of: ptzcal pan pair_view1.png pair.png --focal 260 --format json
# regenerate with: python -m tests.regression.regenerate --only pan_images_known_focal
exit_code: 0
stdout:
  pan_deg: 3.9996455735550573
  tilt_deg: 1.499880744306405
  focal_px: 260.0
  focal_estimated: false
  model: pan-tilt
  first_tilt_deg: 0.0
  matches: 101
  inliers: 101
  rms_px: 0.04027195340928663
  homography_rms_px: 0.03995447051820478
  pure_rotation: true
  standard_errors: {pan_deg: 0.0008528372178043691, tilt_deg: 0.0008738728913049277}
  standard_error_factor: 1.0
  inlier_coverage: {cells_fraction: 0.625, hull_fraction: 0.5124305555555555}
  intrinsics: {fx: 260.0, fy: 260.0, ox: 119.5, oy: 89.5, skew: 0.0}
  image_width: 240
  image_height: 180
  features: lk
