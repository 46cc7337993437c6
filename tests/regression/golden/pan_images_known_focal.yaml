# golden output of: ptzcal pan pair_view1.png pair.png --focal 260 --format json
# regenerate with: python -m tests.regression.regenerate --only pan_images_known_focal
exit_code: 0
stdout:
  pan_deg: 4.001411815677781
  tilt_deg: 1.500847857230835
  focal_px: 260.0
  focal_estimated: false
  model: pan-tilt
  first_tilt_deg: 0.0
  matches: 231
  inliers: 229
  rms_px: 0.10512023102269479
  homography_rms_px: 0.10657368296684687
  pure_rotation: true
  standard_errors: {pan_deg: 0.0012011802246656347, tilt_deg: 0.0012324554486767417}
  intrinsics: {fx: 260.0, fy: 260.0, ox: 119.5, oy: 89.5, skew: 0.0}
