# The recipe study's screen (issue 17, docs/training.md "Recipe"): GAVA on the default data, one
# run per recipe (conf/recipe/), validation only (test=false), 6 epochs of 250 steps = 1,500
# steps, of which the first 500 pre-train with MSE; validation every 250 steps on a fixed subset
# of 10,240 samples; no early stopping, so every recipe trains the same steps.
#   gava-lab campaign recipe_screen [--status]
root: results/recipe_screen
seeds: [1]
overrides:
  - experiment=table1_gava
  - trainer.max_epochs=6
  - trainer.limit_train_batches=250
  - model.loss.pretrain_epochs=2
  - data.val_subset=10240
  - ~callbacks.early_stopping
  - test=false
experiments:
  cslstm_schedule: [recipe=cslstm_schedule]
  ce_from_start: [recipe=ce_from_start]
  mixture_nll: [recipe=mixture_nll]
  balanced_ce: [recipe=balanced_ce]
  loose_clip: [recipe=loose_clip]
  cosine_lr: [recipe=cosine_lr]
  mse_kept: [recipe=mse_kept]
  tf_mixture: [recipe=tf_mixture]   # added after the first four: balanced_ce's heads, the mixture NLL of mixture_nll
