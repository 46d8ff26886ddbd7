# @package _global_
# Teacher-forced MSE pre-training (each maneuver's mode learns its own samples, so modes stay
# bound to maneuvers), then the NLL of the whole mixture (its gradient reaches the maneuver heads)
# with the class-balanced cross-entropy of balanced_ce, from the start.
model:
  loss:
    pretrain_ce: true
    teacher_forcing: true
    mixture_nll: true
    ce_weight: 3.0
    ce_balance: 0.5
