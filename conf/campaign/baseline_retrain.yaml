# Issue 35, item 2: a Table I baseline retrained with the recipe its screen picked, where that
# recipe beat the inherited one by more than the spread of table1_core's three seeds
# (conf/campaign/baseline_recipe_screen.yaml; docs/training.md, "The baselines' recipe screen").
# The rule: a lead at each of the screen's last two validations (steps 750 and 1,000) in 5 s
# validation RMSE larger than the range of table1_core's seeds at step 1,000. STDAN's learning
# rate of 1e-3 (leads 0.70 and 0.30 m; range 0.25) and CS-LSTM's clip of 10 (leads 0.44 and
# 0.23 m; range 0.19) qualified; no S-LSTM change did. Same budget and protocol as table1_core;
# Table I shows each row beside the inherited one.
#   gava-lab campaign baseline_retrain [--workers 2] [--status]
root: results/baseline_retrain
seeds: [1, 2, 3]
serves: [table1]
overrides:
  - +budget=campaign
experiments:
  stdan_lr_double: [experiment=table1_stdan_lr_double]   # with STDAN's decay, conf/budget/model/campaign_stdan.yaml
  cslstm_clip10: [experiment=table1_cslstm_clip10]        # its clip: conf/experiment_recipe/table1_cslstm_clip10.yaml
