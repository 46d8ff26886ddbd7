# @package _global_
# STDAN at the campaign budget (+budget=campaign): its published learning-rate decay, x0.6 per
# epoch of about 2,700 steps, expressed per 500-step epoch of the budget (0.6^(500/2700) = 0.91).
model:
  scheduler:
    gamma: 0.91
