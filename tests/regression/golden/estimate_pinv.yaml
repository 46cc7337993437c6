# golden output of: ptzcal estimate rig.txt --method pinv --no-refine
# regenerate with: python -m tests.regression.regenerate --only estimate_pinv
exit_code: 0
stdout:
  camera_matrix:
  - [-1080.5140987641528, 267.97432579336686, -378.65853203732996, 1977.4257115482385]
  - [94.7025677807284, -81.25173706418022, -1102.0999430634056, 1611.8314825158523]
  - [-0.5878753232995442, -0.6834009455066135, -0.4328576578231268, 3.0792154004913996]
  method: pinv
  refined: false
  points: 40
  inliers: 40
  rms_px: 0.6024633648073343
  max_px: 1.0289016616057802
  points_centroid: [0.28769482727875006, 0.331849772091, 0.2841490166335]
