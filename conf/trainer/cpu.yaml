# The small default: 4 epochs of 300 batches, what the demo trains (its measured wall time is in the README).
_target_: lightning.pytorch.Trainer
default_root_dir: ${paths.output_dir}
accelerator: cpu
devices: 1
max_epochs: 4
limit_train_batches: 300
limit_val_batches: 1.0   # every batch of data.val_subset (a fixed random subset)
limit_test_batches: 1.0
gradient_clip_val: 10.0
gradient_clip_algorithm: norm
log_every_n_steps: 20
num_sanity_val_steps: 1
deterministic: true   # torch.use_deterministic_algorithms: same seed, same threads -> same numbers
