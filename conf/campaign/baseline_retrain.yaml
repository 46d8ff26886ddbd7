# Issue 35, item 2: a Table I baseline retrained with the recipe its screen picked, where that
# recipe beat the inherited one by more than the spread of table1_core's three seeds
# (conf/campaign/baseline_recipe_screen.yaml; docs/training.md, "The baselines' recipe screen").
# Only STDAN qualified: learning rate 1e-3 against the inherited 5e-4. Same budget and protocol
# as table1_core; Table I shows the row beside the inherited one.
#   gava-lab campaign baseline_retrain [--workers 2] [--status]
root: results/baseline_retrain
seeds: [1, 2, 3]
serves: [table1]
overrides:
  - +budget=campaign
experiments:
  stdan_lr_double: [experiment=table1_stdan_lr_double]   # with STDAN's decay, conf/budget/model/campaign_stdan.yaml
