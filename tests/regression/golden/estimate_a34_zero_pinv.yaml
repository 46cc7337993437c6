# golden output of: ptzcal estimate rig_a34.txt --method pinv --no-refine
# regenerate with: python -m tests.regression.regenerate --only estimate_a34_zero_pinv
exit_code: 0
stdout:
  camera_matrix:
  - [-927.3066506061928, 507.3494947953224, -358.9920590520403, 844.2353497967227]
  - [66.21471895345378, -20.728072659866836, -1057.6538122380234, -81.86957263129594]
  - [-0.7202302792687254, -0.46638109510728026, -0.5135727981026915, -0.16315954822690767]
  method: pinv
  refined: false
  points: 30
  inliers: 30
  rms_px: 1.49148051992617
  max_px: 4.310301184558005
  points_centroid: [-1.1462008165666666, -2.1265205471, -1.1860457502199997]
  worst_points:
  - {index: 24, residual_px: 4.310301184558005}
  - {index: 8, residual_px: 3.607611644855622}
  - {index: 26, residual_px: 2.4584881556549902}
  - {index: 19, residual_px: 1.9015319767630525}
  - {index: 23, residual_px: 1.8150652305160768}
  warnings: ['pinv fixes a34 = 1, but the world origin lies near the camera''s principal plane (its depth is 0.0047 of the
      points'' RMS depth, so the true a34 is near 0): the pinv estimate is unreliable; use method=''dlt'' (ptzcal estimate
      --method dlt)']
