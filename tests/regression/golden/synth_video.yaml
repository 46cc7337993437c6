# golden output of: ptzcal synth video pair_view1.png -o video.mp4 --truth video_truth.csv --frames 8 --size 96x64 --focal 90 --pan-amplitude 2 --seed 1 --format json
# regenerate with: python -m tests.regression.regenerate --only synth_video
exit_code: 0
stdout:
  video: video.mp4
  truth: video_truth.csv
  frames: 8
  fps: 30.0
  image_size: [96, 64]
  pan_range_deg: [-2.4008969590648817, 2.4344255736571974]
  tilt_range_deg: [-8.003177943858224, -1.3496602069949755]
  focal_range_px: [90.0, 140.6874557062304]
  first: {pan_deg: 0.0, tilt_deg: -5.0, focal_px: 90.0}
  occluded_fraction: 0.0
  jpeg_quality: 90
  cuts: []
