# golden output of: ptzcal pan --matches sweep_02_03.txt --image-size 640x480 --tilt -4 -o pan_matches_result.yaml
# regenerate with: python -m tests.regression.regenerate --only pan_matches_result
{exit_code: 0, stdout: null}
