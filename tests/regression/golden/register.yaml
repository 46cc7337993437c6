# golden output of: ptzcal register world_obs.txt --intrinsics world_camera.yaml --origin 48.137 11.575 520 -o world_mounted.yaml
# regenerate with: python -m tests.regression.regenerate --only register
exit_code: 0
stdout:
  position: [11.993404274081081, -7.001046985076062, 9.505016256793741]
  orientation: {heading_deg: 35.01085598069083, elevation_deg: 1.4920962489192715, roll_deg: -0.8008194082229554}
  standard_errors: {x_m: 0.00446133740486038, y_m: 0.003916213789099039, z_m: 0.004826667116897944, heading_deg: 0.007571834743658618,
    elevation_deg: 0.008867420927201735, roll_deg: 0.008599894481681606}
  rms_px: 0.3535708335826185
  max_inlier_px: 0.8554852715883121
  sigma_px: 0.2773637815192367
  sigma_estimated: true
  threshold_px: 3.0
  observations: 16
  inliers: 16
  outlier_rows: []
  output: world_mounted.yaml
