# golden output of: ptzcal synth rig --seed 11 --points 40 --noise 0.5 -o rig.txt --truth rig_truth.yaml
# regenerate with: python -m tests.regression.regenerate --only synth_rig
{exit_code: 0, stdout: null}
