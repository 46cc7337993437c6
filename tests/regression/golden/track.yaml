# golden output of: ptzcal track pair_view1.png pair.png --focal 260 -o track.csv --quiet --format json
# regenerate with: python -m tests.regression.regenerate --only track
exit_code: 0
stdout:
  source: pair_view1.png
  frames: 2
  statuses: {tracked: 0, keyframe: 2, lost: 0, relocalized: 0}
  keyframes: 2
  frames_per_second: 13.428387697544148
  median_rms_px: 0.026925057205140487
  median_inliers: 121.5
  last: {frame: 1, pan_deg: 4.00085968542574, tilt_deg: 1.4998262106592024, roll_deg: 0.0034376476662389822, focal_px: 259.99207242061493}
  outputs: {csv: track.csv}
