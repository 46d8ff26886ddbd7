# @package _global_
# Cross-entropy from the start, and the learning rate decayed on a cosine from 1e-3 to 1e-5
# over the run's epochs.
model:
  loss:
    pretrain_ce: true
  scheduler:
    _target_: torch.optim.lr_scheduler.CosineAnnealingLR
    _partial_: true
    T_max: ${trainer.max_epochs}
    eta_min: 1.0e-5
