# golden output of: ptzcal synth sweep --grid 3x2 --zoom 0,1 --size 200x150 --focal-range 175,290 --k1 -0.08,-0.03 --tilt-axis-error 0.3 --base-roll -0.2 --tilt-range -6,-4 --photo {data}/sf-pair/San_Francisco_2315.jpg --photo-focal 420 --jpeg-quality 92 --render . --readings selfcal_readings.txt -o selfcal_truth.yaml
# regenerate with: python -m tests.regression.regenerate --only synth_sweep_selfcal
{exit_code: 0, stdout: null}
