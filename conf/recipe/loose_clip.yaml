# @package _global_
# Cross-entropy from the start, and a gradient-norm clip of 100 instead of 10: the NLL's
# gradient norm is about 220 (issue 17), so clip 10 binds on every step.
model:
  loss:
    pretrain_ce: true
trainer:
  gradient_clip_val: 100.0
