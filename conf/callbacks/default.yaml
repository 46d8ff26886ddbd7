# best.ckpt: the weights of the epoch with the lowest val/rmse_5s, saved only when validation has
# scored them (never at a step between validations, whose score would belong to older weights)
model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: best
  monitor: val/rmse_5s
  mode: min
  save_top_k: 1
  save_last: false
  save_on_train_epoch_end: false
  auto_insert_metric_name: false
# last.ckpt: the resume point, after every epoch and every every_n_train_steps steps. 200 steps
# are about 4 minutes of GAVA on the wide area at one thread on a shared 2-core CPU (the campaign's
# 2,000 steps took about 2,300 s), so a kill loses at most about that much; null: epochs only
last_checkpoint:
  _target_: gava_lab.callbacks.LastCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  every_n_train_steps: 200
# drop with ~callbacks.early_stopping
early_stopping:
  _target_: lightning.pytorch.callbacks.EarlyStopping
  monitor: val/rmse_5s
  mode: min
  patience: 5
  min_delta: 0.0
progress_bar:
  _target_: gava_lab.progress.progress_bar   # tqdm in a terminal, plain log lines otherwise (0: off)
  refresh_rate: 25
lr_monitor:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: epoch
