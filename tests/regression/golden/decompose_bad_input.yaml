# golden output of: ptzcal decompose rig.txt
# regenerate with: python -m tests.regression.regenerate --only decompose_bad_input
{exit_code: 1, stdout: null, stderr: 'ptzcal: error: rig.txt:2: expected 4 columns, got 5'}
