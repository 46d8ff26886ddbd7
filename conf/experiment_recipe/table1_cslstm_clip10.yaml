# @package _global_
# experiment table1_cslstm_clip10's change to the shared recipe (conf/recipe/): CS-LSTM's
# published gradient-norm clip of 10 (Deo & Trivedi 2018) instead of 100, the recipe CS-LSTM's
# screen picked (issue 35, item 2; docs/training.md, "The baselines' recipe screen").
trainer:
  gradient_clip_val: 10.0
