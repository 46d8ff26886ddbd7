# @package _global_
# Table I, CS-LSTM with the recipe its screen picked (issue 35, item 2): the inherited recipe with
# CS-LSTM's published gradient clip of 10 instead of 100 (results/baseline_recipe_screen,
# docs/training.md "The baselines' recipe screen"); the clip is set after the shared
# recipe, in conf/experiment_recipe/table1_cslstm_clip10.yaml.
#   gava-lab campaign baseline_retrain    (its three seeds at the campaign budget)
defaults:
  - override /model: cslstm

task_name: table1_cslstm_clip10
model:
  name: CS-LSTM (clip 10)
  net:
    use_maneuvers: false
report:
  tables: {1: 2}
