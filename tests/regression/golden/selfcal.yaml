# golden output of: ptzcal selfcal frame_00.png frame_01.png frame_02.png frame_03.png frame_04.png frame_05.png frame_06.png frame_07.png frame_08.png frame_09.png frame_10.png frame_11.png --readings selfcal_readings.txt -o selfcal_model.yaml --holdout 0 --window 12 --max-features 800
# regenerate with: python -m tests.regression.regenerate --only selfcal
exit_code: 0
stdout:
  method: joint robust fit of a sweep (docs/selfcal.md)
  readings_units: device
  pan_offset_gauge: 'fixed at 0 deg: a common pan offset is not observable from images'
  head_errors: {tilt_axis_error_deg: 0.297074339366275, tilt_axis_error_deg_se: 0.011722286705706922, base_roll_deg: -0.2026381215201618,
    base_roll_deg_se: 0.010502496112702214, note: 'applied by center, predict and the world commands'}
  frames: 12
  pairs: 54
  pairs_rejected: 0
  matches: 3493
  inliers: 3488
  rms_px: 0.257079928244623
  noise_px: 0.12391874072590774
  distortion: 'k1 (polynomial in zoom); k2 = 0: the data do not support it (Wald F = 0.157 on 2 dof, p = 0.85 >= 0.01)'
  distortion_by_zoom:
  - {zoom: 0.0, field_of_view_deg: 71.06268300334995, k1: -0.08041390261411091, k1_se: 0.0012724767894578203, seen: true}
  - {zoom: 1.0, field_of_view_deg: 46.61627108794609, k1: -0.03405985201184553, k1_se: 0.0027839323946639446, seen: true}
  pixels: square (fx = fy)
  standard_errors: {method: 'pixel noise on the detections (shared between pairs) plus the model error the residuals show,
      clustered by scene point (docs/selfcal.md)', scene_points: 438, largest_widening: 1.0408558076040366, widest: 'ox[0]'}
