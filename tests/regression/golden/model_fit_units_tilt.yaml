# golden output of: ptzcal model fit-units sweep_model.yaml --axis tilt --pairs units_tilt.txt --dry-run
# regenerate with: python -m tests.regression.regenerate --only model_fit_units_tilt
exit_code: 0
stdout:
  axis: tilt
  scale_deg_per_unit: 0.009988718571999998
  direction: -1
  offset_deg: -0.011672600000000699
  standard_errors: {scale_deg_per_unit: 1.8620814514718362e-05, offset_deg: 0.01019904014883086}
  pairs: 4
  rms_deg: 0.005888418575403298
  max_abs_residual_deg: 0.00803669220000014
  residuals_deg: [-0.006413398400001213, 0.00803669220000014, 0.0031668107999998085, -0.004790104600000067]
  range: [-2000.0, 9000.0]
