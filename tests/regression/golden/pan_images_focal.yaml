# golden output of: ptzcal pan pair_view1.png pair.png
# regenerate with: python -m tests.regression.regenerate --only pan_images_focal
exit_code: 0
stdout:
  pan_deg: 3.9997387092737955
  tilt_deg: 1.49992008071537
  focal_px: 259.9932145389252
  focal_estimated: true
  model: pan-tilt
  first_tilt_deg: 0.0
  matches: 101
  inliers: 101
  rms_px: 0.04028869751051707
  homography_rms_px: 0.03997046489469638
  pure_rotation: true
  standard_errors: {pan_deg: 0.008601708331302443, tilt_deg: 0.003456100958826523, focal_px: 0.6069822083259807}
  standard_error_factor: 1.0490001526022021
  inlier_coverage: {cells_fraction: 0.625, hull_fraction: 0.5124305555555555}
  intrinsics: {fx: 259.9932145389252, fy: 259.9932145389252, ox: 119.5, oy: 89.5, skew: 0.0}
  image_width: 240
  image_height: 180
  features: lk
