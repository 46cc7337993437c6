ptzcal_model: 1
camera_name: camera
image_width: 160
image_height: 120
intrinsics:
  fx: 170.0
  fy: 170.0
  ox: 79.5
  oy: 59.5
  skew: 0.0
distortion:
  model: none
  coefficients: []
