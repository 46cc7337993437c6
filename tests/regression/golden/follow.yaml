# golden output of: ptzcal follow world_track.txt --intrinsics world_mounted.yaml --max-rate 60,40 --max-accel 80,60 --dt 0.1 --pan -40 --tilt -10 -o world_follow.csv
# regenerate with: python -m tests.regression.regenerate --only follow
exit_code: 0
stdout:
  steps: 41
  dt_s: 0.1
  duration_s: 4.0
  first_centred_s: 1.4000000000000001
  centred_tolerance_px: 1.0
  max_error_after_centred_px: 2.2737367544323206e-13
  centred_fraction_after: 1.0
  in_view_fraction: 0.9024390243902439
  max_rate_deg_s: [59.99999999999999, 40.0]
  max_accel_deg_s2: [80.0, 59.99999999999999]
  peak_rate_deg_s: [40.0, 11.307873554492641]
  peak_accel_deg_s2: [80.00000000000001, 59.99999999999999]
  output: world_follow.csv
