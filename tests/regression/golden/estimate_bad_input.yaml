# golden output of: ptzcal estimate sweep_00_01.txt
# regenerate with: python -m tests.regression.regenerate --only estimate_bad_input
{exit_code: 1, stdout: null, stderr: 'ptzcal: error: sweep_00_01.txt:2: expected 5 columns, got 4'}
