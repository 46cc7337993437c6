# golden output of: ptzcal pan pair_view1.png pair.png
# regenerate with: python -m tests.regression.regenerate --only pan_images_focal
exit_code: 0
stdout:
  pan_deg: 3.9759925257426794
  tilt_deg: 1.4907000671057191
  focal_px: 261.8249852203881
  focal_estimated: true
  model: pan-tilt
  first_tilt_deg: 0.0
  matches: 231
  inliers: 229
  rms_px: 0.10438488715233668
  homography_rms_px: 0.10657368296684687
  pure_rotation: true
  standard_errors: {pan_deg: 0.011741903419273864, tilt_deg: 0.004816789692888779, focal_px: 0.8437013813523846}
  intrinsics: {fx: 261.8249852203881, fy: 261.8249852203881, ox: 119.5, oy: 89.5, skew: 0.0}
