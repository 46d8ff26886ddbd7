# @package _global_
# The maneuver cross-entropy from the first step, MSE phase included: the heads pick the
# evaluated mode, so they train while the trajectories do.
model:
  loss:
    pretrain_ce: true
