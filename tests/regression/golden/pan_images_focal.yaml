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
  standard_errors: {pan_deg: 0.008199911420379317, tilt_deg: 0.0033586594065626086, focal_px: 0.5819525474238374}
  intrinsics: {fx: 259.9932145389252, fy: 259.9932145389252, ox: 119.5, oy: 89.5, skew: 0.0}
  features: lk
