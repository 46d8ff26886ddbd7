# Re-test a finished run from its directory (or a checkpoint) alone.
#   gava-lab evaluate run_dir=<run dir> [ckpt_path=<file>] [use_run_data=false dataset=...]
defaults:
  - paths: default
  - hydra: default
  - simulation: default
  - dataset: sumo
  - preprocessing: default
  - data: default
  - model: gava
  - model@baselines.constant_velocity: constant_velocity
  - trainer: cpu
  - callbacks: default
  - logger: default
  - _self_
  - experiment: null

task_name: eval
seed: 42
run_dir: null
ckpt_path: null
# true: test on the run's own dataset/preprocessing/data configs; false: on this invocation's
use_run_data: true
metrics:
  speed_thresholds_kmh: ${oc.select:model.net.visual_matrix.speed_thresholds_kmh,null}
  min_k: null
