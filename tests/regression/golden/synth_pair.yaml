# golden output of: ptzcal synth pair {data}/sf-pair/San_Francisco_2315.jpg --pan 4 --tilt 1.5 --focal 260 --image-size 240x180 -o pair.png --first pair_view1.png --truth pair_truth.yaml
# regenerate with: python -m tests.regression.regenerate --only synth_pair
{exit_code: 0, stdout: null}
