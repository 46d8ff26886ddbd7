# @package model
# The learning rate x 0.6 after every epoch (STDAN's published schedule).
scheduler:
  _target_: torch.optim.lr_scheduler.ExponentialLR
  _partial_: true
  gamma: 0.6
