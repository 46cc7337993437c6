# golden output of: ptzcal synth rig --seed 13 --points 60 --noise 0.5 --outliers 0.2 -o rig_outliers.txt
# regenerate with: python -m tests.regression.regenerate --only synth_rig_outliers
{exit_code: 0, stdout: null}
