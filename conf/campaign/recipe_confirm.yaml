# The recipe study's confirmation (issue 17, docs/training.md "Recipe study"): the chosen
# recipe (the default, conf/recipe/balanced_clip_mse.yaml) in long runs on the default data,
# validation only (test=false), epochs of 500 steps (the first pre-trains with MSE), validation
# every epoch on a fixed subset of 10,240 samples, no early stopping.
#   GAVA: 4,000 steps, to see where its curve flattens (the campaign budget; planned 6,000 and
#   cut to 4,000 at step 3,600 to free the machine for the campaign: its validation 5 s RMSE had
#   moved less than 2% per 1,000 steps since step 1,000);
#   the learned visual sector: 3,000 steps, about the campaign's per-run cap, to see it move;
#   CS-LSTM and STDAN: 3,000 steps (planned 6,000, cut with GAVA's), to see that the recipe is
#   not GAVA-specific. STDAN keeps
#   its exponential decay at its published rate per sample (x 0.6 per epoch of about 2,700
#   steps = x 0.91 per 500 steps).
#   gava-lab campaign recipe_confirm [--status]
root: results/recipe_confirm
seeds: [1]
overrides:
  - trainer.limit_train_batches=500
  - model.loss.pretrain_epochs=1
  - data.val_subset=10240
  - ~callbacks.early_stopping
  - test=false
experiments:
  gava: [experiment=table1_gava, trainer.max_epochs=8]
  learned_vm: [experiment=table2_learned_vm, trainer.max_epochs=6]
  cslstm: [experiment=table1_cslstm, trainer.max_epochs=6]
  stdan: [experiment=table1_stdan, trainer.max_epochs=6, model.scheduler.gamma=0.91]
