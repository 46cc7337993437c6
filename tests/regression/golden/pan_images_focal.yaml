# golden output of: ptzcal pan pair_view1.png pair.png
# regenerate with: python -m tests.regression.regenerate --only pan_images_focal
exit_code: 0
stdout:
  pan_deg: 3.977062267699324
  tilt_deg: 1.4911765487111903
  focal_px: 261.7436614590798
  focal_estimated: true
  model: pan-tilt
  first_tilt_deg: 0.0
  matches: 231
  inliers: 229
  rms_px: 0.10487986271907522
  homography_rms_px: 0.10657370001776179
  pure_rotation: true
  standard_errors: {pan_deg: 0.010165339579959697, tilt_deg: 0.00417049027246984, focal_px: 0.7300513904516951}
  intrinsics: {fx: 261.7436614590798, fy: 261.7436614590798, ox: 119.5, oy: 89.5, skew: 0.0}
