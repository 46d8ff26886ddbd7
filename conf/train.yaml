# Train a model on the default (simulated) data, test it and the baselines on the test split.
#   gava-lab train [experiment=table2_no_vm] [trainer=gpu] [seed=1] ...
#   resume: gava-lab train hydra.run.dir=<run dir> ckpt_path=last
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

task_name: train
seed: 42
# null: fresh run; "last": <run_dir>/checkpoints/last.ckpt; or a checkpoint path
ckpt_path: null

# shared by every model's test metrics (RMSE-by-speed bins); the visual-sector thresholds
metrics:
  speed_thresholds_kmh: ${oc.select:model.net.visual_matrix.speed_thresholds_kmh,null}
  min_k: null
