# @package _global_
# Table I, STDAN with the recipe its screen picked (issue 35, item 2): the inherited recipe with
# the learning rate doubled to 1e-3, which led at every validation of the 1,000-step screen
# (results/baseline_recipe_screen, docs/training.md "The baselines' recipe screen").
#   gava-lab campaign baseline_retrain    (its three seeds at the campaign budget)
defaults:
  - override /model: stdan

task_name: table1_stdan_lr_double
model:
  name: STDAN (lr 1e-3)
  optimizer:
    lr: 0.001
report:
  tables: {1: 1}
