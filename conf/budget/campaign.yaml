# @package _global_
# The results campaign's per-run budget (issue 17; docs/training.md, "Budget"): 2,000 training
# steps of 128 samples, in 4 epochs of 500 steps whose first pre-trains with MSE, validation after
# each epoch on a fixed subset of 10,240 samples, no early stopping (every run trains the same
# steps), then the whole test split. Chosen from the recipe study's confirmation: GAVA's
# validation 5 s RMSE moved less than 2% per 1,000 steps after step 1,000, and 33 runs at 2,000
# steps fit in about 10 hours of two single-thread workers. Tables flag runs below it
# (gava_lab.runs.campaign_budget).
# A model's own recipe at this budget is conf/budget/model/campaign_<model>.yaml (conf/train.yaml
# reads it after this file's choice), the same for a campaign's runs and a single run.
#   gava-lab train +budget=campaign [experiment=...] [seed=...]   (a run at this budget; a campaign's
#   runs add their own overrides: gava-lab campaign <name> --dry-run [--only <experiment>] prints each one's command)
trainer:
  max_epochs: 4
  limit_train_batches: 500
  limit_test_batches: 1.0
model:
  loss:
    pretrain_epochs: 1
data:
  val_subset: 10240
callbacks:
  early_stopping: null
