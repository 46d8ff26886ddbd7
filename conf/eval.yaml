# Re-test a finished run from its directory (or a checkpoint) alone; the train config with
# the model, metrics and (by default) data of the evaluated run.
#   gava-lab eval run_dir=<run dir> [ckpt_path=<file>] [use_run_data=false dataset=...]
defaults:
  - train
  - _self_

task_name: eval
run_dir: null
# true: test on the run's own dataset/preprocessing/data configs; false: on this invocation's
use_run_data: true
# with use_run_data=false the files given here are scored whole: every vehicle in test (the run's
# own data keeps its split; preprocessing.split=vehicle_id or rows to cut these files instead)
preprocessing:
  split: test_only
