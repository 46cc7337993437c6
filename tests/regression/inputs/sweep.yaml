seed: 6
noise_px: 0.3
points_per_pair: 60
frames_count: 4
image_width: 640
image_height: 480
model:
  ptzcal_model: 1
  camera_name: synthetic-ptz
  image_width: 640
  image_height: 480
  ptz:
    pan:
      scale_deg_per_unit: 0.01
      offset_deg: 2.5
      direction: 1
      range: [-17000.0, 17000.0]
    tilt:
      scale_deg_per_unit: 0.01
      offset_deg: 0.0
      direction: -1
      range: [-2000.0, 9000.0]
    zoom:
    - zoom: 0.0
      fx: 500.0
      fy: 500.0
      ox: 319.5
      oy: 239.5
      skew: 0.0
    - zoom: 0.25
      fx: 658.0370064762462
      fy: 658.0370064762462
      ox: 320.25
      oy: 239.0
      skew: 0.0
    - zoom: 0.5
      fx: 866.0254037844386
      fy: 866.0254037844386
      ox: 321.0
      oy: 238.5
      skew: 0.0
    - zoom: 0.75
      fx: 1139.7535284773887
      fy: 1139.7535284773887
      ox: 321.75
      oy: 238.0
      skew: 0.0
    - zoom: 1.0
      fx: 1500.0
      fy: 1500.0
      ox: 322.5
      oy: 237.5
      skew: 0.0
frames:
- index: 0
  device_pan: -1450.0
  device_tilt: 800.0
  zoom: 0.0
  pan_deg: -12.0
  tilt_deg: -8.0
  intrinsics:
    fx: 500.0
    fy: 500.0
    ox: 319.5
    oy: 239.5
    skew: 0.0
- index: 1
  device_pan: -850.0
  device_tilt: 600.0
  zoom: 0.0
  pan_deg: -6.0
  tilt_deg: -6.0
  intrinsics:
    fx: 500.0
    fy: 500.0
    ox: 319.5
    oy: 239.5
    skew: 0.0
- index: 2
  device_pan: -250.0
  device_tilt: 400.0
  zoom: 1.0
  pan_deg: 0.0
  tilt_deg: -4.0
  intrinsics:
    fx: 1500.0
    fy: 1500.0
    ox: 322.5
    oy: 237.5
    skew: 0.0
- index: 3
  device_pan: 350.0
  device_tilt: 200.0
  zoom: 1.0
  pan_deg: 6.0
  tilt_deg: -2.0
  intrinsics:
    fx: 1500.0
    fy: 1500.0
    ox: 322.5
    oy: 237.5
    skew: 0.0
pairs:
- first: 0
  second: 1
  pan_deg: 6.000000000000001
  tilt_deg: 1.9999999999999996
  first_tilt_deg: -8.0
  matches: 60
  matches_file: sweep_00_01.txt
- first: 1
  second: 2
  pan_deg: 6.000000000000001
  tilt_deg: 2.0000000000000004
  first_tilt_deg: -6.000000000000001
  matches: 60
  matches_file: sweep_01_02.txt
- first: 2
  second: 3
  pan_deg: 6.000000000000001
  tilt_deg: 2.0
  first_tilt_deg: -4.0
  matches: 60
  matches_file: sweep_02_03.txt
pan_pairs_file: units_pan.txt
tilt_pairs_file: units_tilt.txt
