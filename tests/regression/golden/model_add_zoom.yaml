# golden output of: ptzcal model add-zoom sweep_model.yaml pan_matches_result.yaml --zoom 1 --replace -o model_zoomed.yaml
# regenerate with: python -m tests.regression.regenerate --only model_add_zoom
{exit_code: 0, stdout: null}
