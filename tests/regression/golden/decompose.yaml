# golden output of: ptzcal decompose estimate.yaml --image-size 1280x960 -o camera.yaml
# regenerate with: python -m tests.regression.regenerate --only decompose
{exit_code: 0, stdout: null}
