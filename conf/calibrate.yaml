# gava-lab calibrate run_dir=<run dir>: fit the post-hoc calibration of a finished training run
# on its validation split (never test) and write <run dir>/calibration.json (docs/calibration.md);
# gava-lab eval, the Predictor and the scene explorer then use it.
defaults:
  - paths: default
  - hydra: default
  - _self_

task_name: calibrate
run_dir: null
checkpoint: best     # best, last or a checkpoint path
samples: null        # validation samples scored: null = the whole split, N = a random N (sample_seed)
sample_seed: 0
half_seed: 0         # draws which validation vehicles fit the density and which the regions
batch_size: 512
