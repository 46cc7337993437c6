# golden output of: ptzcal model fit-units sweep_model.yaml --axis pan --pairs units_pan.txt --dry-run
# regenerate with: python -m tests.regression.regenerate --only model_fit_units_pan
exit_code: 0
stdout:
  axis: pan
  scale_deg_per_unit: 0.010003272577313167
  direction: 1
  offset_deg: 2.4973686449919916
  standard_errors: {scale_deg_per_unit: 9.573028197365702e-06, offset_deg: 0.008304291590667924}
  pairs: 4
  rms_deg: 0.00908177196260746
  max_abs_residual_deg: 0.012587390215300122
  residuals_deg: [-0.007237947887901441, 0.004563226724200398, 0.012587390215300122, -0.00991266905159982]
  range: [-17000.0, 17000.0]
