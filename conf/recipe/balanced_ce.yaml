# @package _global_
# Cross-entropy from the start, each class weighted by frequency^-0.5 (normalised), and weight 3:
# lane changes are 6% of the labels and are otherwise learned away by the base rate.
model:
  loss:
    pretrain_ce: true
    ce_weight: 3.0
    ce_balance: 0.5
