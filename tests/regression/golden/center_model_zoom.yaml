# golden output of: ptzcal center 600 50 --intrinsics sweep_model.yaml --zoom 0.5 --max-rate 100,60 --max-accel 100
# regenerate with: python -m tests.regression.regenerate --only center_model_zoom
exit_code: 0
stdout: {u: 600.0, v: 50.0, pan_deg: 17.856939553530523, tilt_deg: 11.704681531875181, delta_pan_deg: 17.856939553530523,
  delta_tilt_deg: 11.704681531875181, reachable: true, clamped: false, slew_time_s: 0.8451494436732601, pan_time_s: 0.8451494436732601,
  tilt_time_s: 0.68424210720695}
