# golden output of: ptzcal calibrate --corners {data}/zhang/data1.txt --corners {data}/zhang/data2.txt --corners {data}/zhang/data3.txt --corners {data}/zhang/data4.txt --corners {data}/zhang/data5.txt --model-points {data}/zhang/Model.txt --image-size 640x480 --dist-model k1k2
# regenerate with: python -m tests.regression.regenerate --only calibrate_zhang
exit_code: 0
stdout:
  ptzcal_model: 1
  camera_name: camera
  image_width: 640
  image_height: 480
  intrinsics: {fx: 832.2069410166778, fy: 832.2425157475592, ox: 304.06834196506344, oy: 206.37244698574918, skew: 0.0}
  distortion:
    model: plumb_bob
    coefficients: [-0.2285311674179954, 0.19101056096765254, 0.0, 0.0, 0.0]
  standard_errors: {fx: 1.40387764328225, fy: 1.3831203240041061, ox: 0.7106709199128007, oy: 0.6544760457601874, k1: 0.004132891407754752,
    k2: 0.02487558003840048}
  reprojection_rms_px: 0.33688908285710684
  provenance:
    command: ptzcal calibrate
    inputs: ['{data}/zhang/data1.txt', '{data}/zhang/data2.txt', '{data}/zhang/data3.txt', '{data}/zhang/data4.txt', '{data}/zhang/data5.txt',
      '{data}/zhang/Model.txt']
    created: '2026-12-13T19:42:26Z'
    ptzcal_version: 0.1.0
  calibration:
    dist_model: k1k2
    model_points: '{data}/zhang/Model.txt'
    corner_files: 5
    views: 5
    points: 1280
    per_image:
    - {file: '{data}/zhang/data1.txt', rms_px: 0.3478364008074199}
    - {file: '{data}/zhang/data2.txt', rms_px: 0.23301392458352774}
    - {file: '{data}/zhang/data3.txt', rms_px: 0.5406281118344682}
    - {file: '{data}/zhang/data4.txt', rms_px: 0.23654538463943353}
    - {file: '{data}/zhang/data5.txt', rms_px: 0.2096500552471073}
