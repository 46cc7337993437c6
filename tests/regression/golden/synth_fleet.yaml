# golden output of: ptzcal synth fleet 2 --presets 1 --photo pair_view1.png --size 160x120 --focal 170 --broken 1 --drifted 0.5 --seed 3 -o fleet
# regenerate with: python -m tests.regression.regenerate --only synth_fleet
exit_code: 0
stdout: {cameras: 2, presets: 2, manifest: fleet/manifest.csv, truth: fleet/truth.csv, camera: fleet/camera.yaml}
