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
    fx: 1499.4233171561607
    fy: 1499.4233171561607
    ox: 319.5
    oy: 239.5
    skew: 0.0
    standard_errors:
      fx: 23.551477445459078
      fy: 23.551477445459078
    reprojection_rms_px: 0.5588338990069456
    provenance:
      from: pan_matches_result.yaml
      kind: pan result
