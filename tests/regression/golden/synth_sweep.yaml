# golden output of: ptzcal synth sweep --seed 6 --frames 4 --points 60 --noise 0.3 --size 640x480 --focal-range 500,1500 --zoom 0,1 --pan-range -12,6 --tilt-range -8,-2 --matches sweep --model-out sweep_model.yaml --unit-pairs units --angle-noise 0.01 -o sweep.yaml
# regenerate with: python -m tests.regression.regenerate --only synth_sweep
{exit_code: 0, stdout: null}
