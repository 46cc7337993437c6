# golden output of: ptzcal center --world 30 25 0 --intrinsics world_mounted.yaml --pan -10 --tilt -20 --max-rate 100 --max-accel 100
# regenerate with: python -m tests.regression.regenerate --only center_world
exit_code: 0
stdout: {world_x_m: 30.0, world_y_m: 25.0, world_z_m: 0.0, range_m: 37.92953772219799, pan_deg: -5.912921020159029, tilt_deg: -15.916717686198378,
  delta_pan_deg: 4.0870789798409595, delta_tilt_deg: 4.083282313801621, slew_time_s: 0.4043305073743983, pan_time_s: 0.4043305073743983,
  tilt_time_s: 0.4041426636128198, pan_se_deg: 0.0029440230138351835, tilt_se_deg: 0.0033267337432965395}
