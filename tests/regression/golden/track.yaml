# golden output of: ptzcal track pair_view1.png pair.png --focal 260 -o track.csv --quiet --format json
# regenerate with: python -m tests.regression.regenerate --only track
exit_code: 0
stdout:
  source: pair_view1.png
  frames: 2
  statuses: {tracked: 0, keyframe: 2, lost: 0, relocalized: 0}
  keyframes: 2
  frames_per_second: 19.70746262180172
  median_rms_px: 0.08327273254240523
  median_inliers: 95.0
  last: {frame: 1, pan_deg: 4.007217123699058, tilt_deg: 1.4985018156144732, roll_deg: 0.013253161113887687, focal_px: 260.0172440514324}
  outputs: {csv: track.csv}
