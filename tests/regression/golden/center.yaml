# golden output of: ptzcal center 1100 150 --intrinsics camera.yaml --pan 10 --tilt 15
# regenerate with: python -m tests.regression.regenerate --only center
exit_code: 0
stdout: {u: 1100.0, v: 150.0, pan_deg: 38.707683715871845, tilt_deg: 29.716898837518595, delta_pan_deg: 28.707683715871838,
  delta_tilt_deg: 14.716898837518597}
