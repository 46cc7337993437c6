# golden output of: ptzcal synth rig --seed 12 --points 30 --noise 0.3 --a34-zero -o rig_a34.txt --truth rig_a34_truth.yaml
# regenerate with: python -m tests.regression.regenerate --only synth_rig_a34_zero
{exit_code: 0, stdout: null}
