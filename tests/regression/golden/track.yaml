# golden output of: ptzcal track pair_view1.png pair.png --focal 260 -o track.csv --quiet --format json
# regenerate with: python -m tests.regression.regenerate --only track
exit_code: 0
stdout:
  source: pair_view1.png
  frames: 2
  statuses: {tracked: 0, keyframe: 2, lost: 0, relocalized: 0}
  keyframes: 2
  frames_per_second: 25.836835064153664
  median_rms_px: 0.026925057205140487
  median_inliers: 121.5
  last: {frame: 1, pan_deg: 4.000487242080128, tilt_deg: 1.4998061543265686, roll_deg: 0.0021279906138481634, focal_px: 259.99587373793827}
  outputs: {csv: track.csv}
