# @package _global_
# Cross-entropy from the start, and the learning rate decayed on a cosine from its start to 1e-5
# over the run's epochs (model/scheduler/cosine.yaml, for every model: it replaces STDAN's).
defaults:
  - override /model/scheduler: cosine

model:
  loss:
    pretrain_ce: true
