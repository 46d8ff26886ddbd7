# @package _global_
# The tests' tiny run (lightning-hydra-template's debug group): the tiny simulation, one epoch
# of 2 training batches, 2 validation and 2 test batches of small batches, no progress bar.
#   gava-lab train +debug=tiny [model.net.d_model=16]
defaults:
  - override /simulation: tiny

trainer:
  max_epochs: 1
  limit_train_batches: 2
  limit_val_batches: 2
  limit_test_batches: 2
data:
  batch_size: 16
  eval_batch_size: 64
callbacks:
  progress_bar:
    refresh_rate: 0
