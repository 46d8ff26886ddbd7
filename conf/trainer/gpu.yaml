# Full-length training on one GPU (every batch of every split).
defaults:
  - cpu

accelerator: gpu
devices: 1
max_epochs: 20
limit_train_batches: 1.0
limit_val_batches: 1.0
# CUDA has ops without a deterministic kernel: warn about them instead of failing
deterministic: warn
