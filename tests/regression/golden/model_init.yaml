# golden output of: ptzcal model init camera.yaml --name regression --zoom 0 -o model_init.yaml
# regenerate with: python -m tests.regression.regenerate --only model_init
{exit_code: 0, stdout: null}
