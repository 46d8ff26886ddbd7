# The small default, what the demo trains: 2 epochs of 250 batches (one of MSE pre-training, one of
# NLL + cross-entropy), so that `make demo` takes about 15 minutes (issue 18; its wall time and output
# are in docs/usage.md, "The main job"). Results use the campaign budget instead (+budget=campaign: 2,000 steps).
_target_: lightning.pytorch.Trainer
default_root_dir: ${paths.output_dir}
accelerator: cpu
devices: 1
max_epochs: 2
limit_train_batches: 250
limit_val_batches: 1.0   # every batch of data.val_subset (a fixed random subset)
limit_test_batches: 1.0
gradient_clip_val: 10.0
gradient_clip_algorithm: norm
log_every_n_steps: 20
num_sanity_val_steps: 1
deterministic: true   # torch.use_deterministic_algorithms: same seed, same threads -> same numbers
