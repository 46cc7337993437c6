# golden output of: ptzcal model show sweep_model.yaml
# regenerate with: python -m tests.regression.regenerate --only model_show
exit_code: 0
stdout: {camera: synthetic-ptz (640x480 px), pan: 'deg = +2.5 + 0.01 * device, device -17000..17000 = -167.5..172.5 deg',
  tilt: 'deg = +0 - 0.01 * device, device -2000..9000 = -90..20 deg', zoom table: '5 steps, zoom 0..1, fx 500.0..1500.0 px,
    horizontal field of view 65.24..24.09 deg zoom         fx         fy        ox        oy  distortion 0     500.00     500.00    319.50    239.50  (model''s)
    0.25     658.04     658.04    320.25    239.00  (model''s) 0.5     866.03     866.03    321.00    238.50  (model''s) 0.75    1139.75    1139.75    321.75    238.00  (model''s)
    1    1500.00    1500.00    322.50    237.50  (model''s)'}
