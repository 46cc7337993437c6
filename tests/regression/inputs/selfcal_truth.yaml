seed: 0
noise_px: 0.5
points_per_pair: 60
frames_count: 12
image_width: 200
image_height: 150
model:
  ptzcal_model: 1
  camera_name: synthetic-ptz
  image_width: 200
  image_height: 150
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
      fx: 175.0
      fy: 175.0
      ox: 99.5
      oy: 74.5
      skew: 0.0
      distortion:
        model: plumb_bob
        coefficients: [-0.08, 0.0, 0.0, 0.0, 0.0]
    - zoom: 0.25
      fx: 198.5537235642808
      fy: 198.5537235642808
      ox: 100.25
      oy: 74.0
      skew: 0.0
      distortion:
        model: plumb_bob
        coefficients: [-0.0675, 0.0, 0.0, 0.0, 0.0]
    - zoom: 0.5
      fx: 225.2776065213762
      fy: 225.2776065213762
      ox: 101.0
      oy: 73.5
      skew: 0.0
      distortion:
        model: plumb_bob
        coefficients: [-0.055, 0.0, 0.0, 0.0, 0.0]
    - zoom: 0.75
      fx: 255.59832920267516
      fy: 255.59832920267516
      ox: 101.75
      oy: 73.0
      skew: 0.0
      distortion:
        model: plumb_bob
        coefficients: [-0.042499999999999996, 0.0, 0.0, 0.0, 0.0]
    - zoom: 1.0
      fx: 290.0
      fy: 290.0
      ox: 102.5
      oy: 72.5
      skew: 0.0
      distortion:
        model: plumb_bob
        coefficients: [-0.03, 0.0, 0.0, 0.0, 0.0]
head_errors:
  tilt_axis_error_deg: 0.3
  base_roll_deg: -0.2
frames:
- index: 0
  device_pan: -2035.0
  device_tilt: 1196.0
  zoom: 0.0
  pan_deg: -17.85
  tilt_deg: -11.96
  intrinsics:
    fx: 175.0
    fy: 175.0
    ox: 99.5
    oy: 74.5
    skew: 0.0
  distortion:
    model: plumb_bob
    coefficients: [-0.08, 0.0, 0.0, 0.0, 0.0]
  base_from_camera:
  - [0.9516387035968459, 0.06196750885710293, -0.30090497779624614]
  - [0.0018211006005910799, 0.9782914188175051, 0.20722592371765466]
  - [0.3072140319209346, -0.19775218763411337, 0.9308671284758129]
  image: frame_00.png
- index: 1
  device_pan: -250.0
  device_tilt: 1196.0
  zoom: 0.0
  pan_deg: 0.0
  tilt_deg: -11.96
  intrinsics:
    fx: 175.0
    fy: 175.0
    ox: 99.5
    oy: 74.5
    skew: 0.0
  distortion:
    model: plumb_bob
    coefficients: [-0.08, 0.0, 0.0, 0.0, 0.0]
  base_from_camera:
  - [0.9999980801671688, -0.00163166943681379, -0.0010850423150097384]
  - [0.0018211006005910799, 0.9782914188175051, 0.20722592371765466]
  - [0.0007233633795823043, -0.2072275018497344, 0.9782925120957123]
  image: frame_01.png
- index: 2
  device_pan: 1535.0
  device_tilt: 1196.0
  zoom: 0.0
  pan_deg: 17.85
  tilt_deg: -11.96
  intrinsics:
    fx: 175.0
    fy: 175.0
    ox: 99.5
    oy: 74.5
    skew: 0.0
  distortion:
    model: plumb_bob
    coefficients: [-0.08, 0.0, 0.0, 0.0, 0.0]
  base_from_camera:
  - [0.9520821630764119, -0.06507375797495739, 0.29883935613429036]
  - [0.0018211006005910799, 0.9782914188175051, 0.20722592371765466]
  - [-0.30583694731726424, -0.1967518891676758, 0.9315323160065934]
  image: frame_02.png
- index: 3
  device_pan: 1535.0
  device_tilt: -196.0
  zoom: 0.0
  pan_deg: 17.85
  tilt_deg: 1.96
  intrinsics:
    fx: 175.0
    fy: 175.0
    ox: 99.5
    oy: 74.5
    skew: 0.0
  distortion:
    model: plumb_bob
    coefficients: [-0.08, 0.0, 0.0, 0.0, 0.0]
  base_from_camera:
  - [0.951824205731006, 0.00882527780857034, 0.3065172031977014]
  - [0.0017473705507869471, 0.9994134364139579, -0.034201313006989746]
  - [-0.3066392474565147, 0.033089236722012784, 0.9512504792810657]
  image: frame_03.png
- index: 4
  device_pan: -250.0
  device_tilt: -196.0
  zoom: 0.0
  pan_deg: 0.0
  tilt_deg: 1.96
  intrinsics:
    fx: 175.0
    fy: 175.0
    ox: 99.5
    oy: 74.5
    skew: 0.0
  distortion:
    model: plumb_bob
    coefficients: [-0.08, 0.0, 0.0, 0.0, 0.0]
  base_from_camera:
  - [0.9999984662203348, -0.0017422650730130411, 0.00017907929266629318]
  - [0.0017473705507869471, 0.9994134364139579, -0.034201313006989746]
  - [-0.0001193864981709361, 0.034201573467593595, 0.9994149479166323]
  image: frame_04.png
- index: 5
  device_pan: -2035.0
  device_tilt: -196.0
  zoom: 0.0
  pan_deg: -17.85
  tilt_deg: 1.96
  intrinsics:
    fx: 175.0
    fy: 175.0
    ox: 99.5
    oy: 74.5
    skew: 0.0
  distortion:
    model: plumb_bob
    coefficients: [-0.08, 0.0, 0.0, 0.0, 0.0]
  base_from_camera:
  - [0.9518973958811304, -0.012142070551028877, -0.30617628555695864]
  - [0.0017473705507869471, 0.9994134364139579, -0.034201313006989746]
  - [0.30641196845241, 0.03202113736233741, 0.9513602642275647]
  image: frame_05.png
- index: 6
  device_pan: -1392.0
  device_tilt: 935.0
  zoom: 1.0
  pan_deg: -11.42
  tilt_deg: -9.35
  intrinsics:
    fx: 290.0
    fy: 290.0
    ox: 102.5
    oy: 72.5
    skew: 0.0
  distortion:
    model: plumb_bob
    coefficients: [-0.03, 0.0, 0.0, 0.0, 0.0]
  base_from_camera:
  - [0.9800881013193734, 0.030525195992498075, -0.1962027677220813]
  - [0.0017917034263172003, 0.9867130546898312, 0.1624627265051716]
  - [0.19855503884570025, -0.15957932232680286, 0.9670110322197472]
  image: frame_06.png
- index: 7
  device_pan: -250.0
  device_tilt: 935.0
  zoom: 1.0
  pan_deg: 0.0
  tilt_deg: -9.35
  intrinsics:
    fx: 290.0
    fy: 290.0
    ox: 102.5
    oy: 72.5
    skew: 0.0
  distortion:
    model: plumb_bob
    coefficients: [-0.03, 0.0, 0.0, 0.0, 0.0]
  base_from_camera:
  - [0.9999982340918201, -0.001675765422099531, -0.0008506606205802003]
  - [0.0017917034263172003, 0.9867130546898312, 0.1624627265051716]
  - [0.0005671085199796574, -0.16246396374246247, 0.9867143147198253]
  image: frame_07.png
- index: 8
  device_pan: 892.0
  device_tilt: 935.0
  zoom: 1.0
  pan_deg: 11.42
  tilt_deg: -9.35
  intrinsics:
    fx: 290.0
    fy: 290.0
    ox: 102.5
    oy: 72.5
    skew: 0.0
  distortion:
    model: plumb_bob
    coefficients: [-0.03, 0.0, 0.0, 0.0, 0.0]
  base_from_camera:
  - [0.9803126757347078, -0.033810373629464416, 0.19453512903558978]
  - [0.0017917034263172003, 0.9867130546898312, 0.1624627265051716]
  - [-0.19744327689918864, -0.15891572087020872, 0.9673478929876326]
  image: frame_08.png
- index: 9
  device_pan: 892.0
  device_tilt: 65.0
  zoom: 1.0
  pan_deg: 11.42
  tilt_deg: -0.65
  intrinsics:
    fx: 290.0
    fy: 290.0
    ox: 102.5
    oy: 72.5
    skew: 0.0
  distortion:
    model: plumb_bob
    coefficients: [-0.03, 0.0, 0.0, 0.0, 0.0]
  base_from_camera:
  - [0.9802084660371014, -0.003956615597174601, 0.1979285434246626]
  - [0.0017455529853294364, 0.9999341284476433, 0.011344241289187944]
  - [-0.1979603903662744, -0.01077422659257284, 0.980150804665978]
  image: frame_09.png
- index: 10
  device_pan: -250.0
  device_tilt: 65.0
  zoom: 1.0
  pan_deg: 0.0
  tilt_deg: -0.65
  intrinsics:
    fx: 290.0
    fy: 290.0
    ox: 102.5
    oy: 72.5
    skew: 0.0
  distortion:
    model: plumb_bob
    coefficients: [-0.03, 0.0, 0.0, 0.0, 0.0]
  base_from_camera:
  - [0.9999984757371723, -0.0017449914350410225, -5.9398851309841587e-05]
  - [0.0017455529853294364, 0.9999341284476433, 0.011344241289187944]
  - [3.959933472862592e-05, -0.01134432768142487, 0.9999356502602301]
  image: frame_10.png
- index: 11
  device_pan: -1392.0
  device_tilt: 65.0
  zoom: 1.0
  pan_deg: -11.42
  tilt_deg: -0.65
  intrinsics:
    fx: 290.0
    fy: 290.0
    ox: 102.5
    oy: 72.5
    skew: 0.0
  distortion:
    model: plumb_bob
    coefficients: [-0.03, 0.0, 0.0, 0.0, 0.0]
  base_from_camera:
  - [0.9801927847395526, 0.0005357269909922904, -0.19804498918455904]
  - [0.0017455529853294364, 0.9999341284476433, 0.011344241289187944]
  - [0.19803802106993593, -0.011465241482107187, 0.9801272827793647]
  image: frame_11.png
pairs:
- first: 0
  second: 1
  pan_deg: 17.85
  tilt_deg: 0.0
  first_tilt_deg: -11.96
  matches: 60
- first: 1
  second: 2
  pan_deg: 17.85
  tilt_deg: 0.0
  first_tilt_deg: -11.96
  matches: 60
- first: 2
  second: 3
  pan_deg: 0.0
  tilt_deg: 13.920000000000002
  first_tilt_deg: -11.96
  matches: 60
- first: 3
  second: 4
  pan_deg: -17.85
  tilt_deg: 0.0
  first_tilt_deg: 1.96
  matches: 60
- first: 4
  second: 5
  pan_deg: -17.85
  tilt_deg: 0.0
  first_tilt_deg: 1.96
  matches: 60
- first: 5
  second: 6
  pan_deg: 6.4300000000000015
  tilt_deg: -11.309999999999999
  first_tilt_deg: 1.96
  matches: 60
- first: 6
  second: 7
  pan_deg: 11.42
  tilt_deg: 0.0
  first_tilt_deg: -9.35
  matches: 60
- first: 7
  second: 8
  pan_deg: 11.42
  tilt_deg: 0.0
  first_tilt_deg: -9.35
  matches: 60
- first: 8
  second: 9
  pan_deg: 0.0
  tilt_deg: 8.7
  first_tilt_deg: -9.35
  matches: 60
- first: 9
  second: 10
  pan_deg: -11.42
  tilt_deg: 0.0
  first_tilt_deg: -0.65
  matches: 60
- first: 10
  second: 11
  pan_deg: -11.42
  tilt_deg: 0.0
  first_tilt_deg: -0.65
  matches: 60
render:
  jpeg_quality: 92
  occluded_frames: []
