# @package _global_
# Cross-entropy from the start, and 0.1 x the MSE kept beside the NLL: the NLL weights an error
# by 1/sigma^2, so with sigma of metres at 5 s it hardly sees the 5 s error.
model:
  loss:
    pretrain_ce: true
    mse_weight: 0.1
