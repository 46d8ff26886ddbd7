# Issue 35, item 2: the baselines' recipe screened as GAVA's was (recipe_screen). Every Table I
# baseline inherits the recipe that was screened on GAVA (recipe/balanced_clip_mse: clip 100,
# 0.1 x MSE beside the NLL, Adam at 1e-3, 500 MSE steps; STDAN 5e-4 with its decay). Here each
# baseline trains 1,000 steps (4 epochs of 250, the first two MSE as the campaign's 500), seed 1,
# validation only (test=false) every 250 steps on the fixed 10,240-sample subset, once with the
# inherited recipe and once per change of one thing: the learning rate halved or doubled, the
# published clip of 10, and the pre-training schedule (none, or 750 of the 1,000 steps).
# Each run keeps its slim best checkpoint (CS-LSTM 2.4 MB, S-LSTM larger). docs/training.md, "The
# baselines' recipe screen", reads it with
#   gava-lab curves results/baseline_recipe_screen/*/seed1 --table
#   gava-lab campaign baseline_recipe_screen [--workers 2] [--status]
root: results/baseline_recipe_screen
seeds: [1]
serves: []
overrides:
  - trainer.max_epochs=4
  - trainer.limit_train_batches=250
  - model.loss.pretrain_epochs=2
  - data.val_subset=10240
  - ~callbacks.early_stopping
  - test=false
experiments:
  cslstm_inherited: [experiment=table1_cslstm]
  cslstm_lr_half: [experiment=table1_cslstm, model.optimizer.lr=0.0005]
  cslstm_lr_double: [experiment=table1_cslstm, model.optimizer.lr=0.002]
  cslstm_clip10: [experiment=table1_cslstm, trainer.gradient_clip_val=10.0]
  cslstm_no_pretrain: [experiment=table1_cslstm, model.loss.pretrain_epochs=0]
  cslstm_long_pretrain: [experiment=table1_cslstm, model.loss.pretrain_epochs=3]
  slstm_inherited: [experiment=table1_slstm]
  slstm_lr_half: [experiment=table1_slstm, model.optimizer.lr=0.0005]
  slstm_lr_double: [experiment=table1_slstm, model.optimizer.lr=0.002]
  slstm_clip10: [experiment=table1_slstm, trainer.gradient_clip_val=10.0]
  slstm_no_pretrain: [experiment=table1_slstm, model.loss.pretrain_epochs=0]
  slstm_long_pretrain: [experiment=table1_slstm, model.loss.pretrain_epochs=3]
  # STDAN's x0.91 per 500 steps of table1_core is x0.954 per 250-step epoch
  stdan_inherited: [experiment=table1_stdan, model.scheduler.gamma=0.954]
  stdan_lr_half: [experiment=table1_stdan, model.scheduler.gamma=0.954, model.optimizer.lr=0.00025]
  stdan_lr_double: [experiment=table1_stdan, model.scheduler.gamma=0.954, model.optimizer.lr=0.001]
  stdan_clip10: [experiment=table1_stdan, model.scheduler.gamma=0.954, trainer.gradient_clip_val=10.0]
  stdan_no_pretrain: [experiment=table1_stdan, model.scheduler.gamma=0.954, model.loss.pretrain_epochs=0]
  stdan_long_pretrain: [experiment=table1_stdan, model.scheduler.gamma=0.954, model.loss.pretrain_epochs=3]
