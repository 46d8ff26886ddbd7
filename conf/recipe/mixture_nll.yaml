# @package _global_
# No teacher forcing: winner-takes-all MSE, then the NLL of the whole mixture weighted by the
# predicted maneuver probabilities, so the trajectory loss reaches the maneuver heads too; the
# cross-entropy from the start.
model:
  loss:
    pretrain_ce: true
    teacher_forcing: false
