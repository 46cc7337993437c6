# golden output of: ptzcal estimate rig.txt -o estimate.yaml
# regenerate with: python -m tests.regression.regenerate --only estimate
{exit_code: 0, stdout: null}
