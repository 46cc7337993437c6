# golden output of: ptzcal locate 1200 800 --intrinsics world_mounted.yaml --pan -10 --tilt -20
# regenerate with: python -m tests.regression.regenerate --only locate
exit_code: 0
stdout:
  pixel: [1200.0, 800.0]
  world: [22.465640637592017, 7.532729299513967, 0.0]
  range_m: 20.279144991484863
  ground_range_m: 17.913636915594562
  uncertainty: {semi_major_m: 0.028051696737410432, semi_minor_m: 0.013158033150562295, major_azimuth_deg: 36.77841825240154,
    pixel_sigma_px: 1.0, mount_covariance: true}
