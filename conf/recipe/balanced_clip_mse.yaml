# @package _global_
# The recipe chosen from the recipe screen (docs/training.md, "Recipe study"): the default.
# balanced_ce (the maneuver cross-entropy from the first step, weight 3, classes weighted by
# frequency^-0.5: the only screened recipe whose lateral head left the base rate), with
# loose_clip's gradient-norm clip of 100 and mse_kept's 0.1 x MSE beside the NLL, which each
# lowered the 5 s RMSE of the true maneuver's mode in the screen.
model:
  loss:
    pretrain_ce: true
    ce_weight: 3.0
    ce_balance: 0.5
    mse_weight: 0.1
trainer:
  gradient_clip_val: 100.0
