# @package model
# The learning rate on a cosine from its start to 1e-5 over the run's epochs.
scheduler:
  _target_: torch.optim.lr_scheduler.CosineAnnealingLR
  _partial_: true
  T_max: ${trainer.max_epochs}
  eta_min: 1.0e-5
