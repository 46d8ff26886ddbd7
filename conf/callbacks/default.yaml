model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: best
  monitor: val/rmse_5s
  mode: min
  save_top_k: 1
  save_last: true
  auto_insert_metric_name: false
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
