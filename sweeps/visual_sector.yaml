# The adaptive visual sector of GAVA (Sec. III-C; issue 35, item 5): speed thresholds, central
# radii, field weights and the nearby area, on the default data at the demo budget (the trainer's
# defaults: 2 epochs of 250 steps, the first MSE pre-training, validation on the fixed 10,240
# samples after each), validation only. Trial 0 is GAVA's default sector; from the seventh
# finished trial on, one whose first validation is above the median of the earlier trials' there is
# pruned. The journal, each trial's config.yaml, metrics.json, learning curves and slim best
# checkpoint and the best trial's experiment config are committed under sweep_dir; rerunning
# the command resumes the study until 24 trials are complete or pruned.
#   gava-lab sweep sweeps/visual_sector.yaml --workers 2
# The best trial at the campaign budget, seeds 1-3, beside table1_core's GAVA (the claims ledger):
#   gava-lab campaign sector_confirm
study_name: visual_sector
sweep_dir: results/optuna/visual_sector
config_name: train
# exported with the best trial: its runs are "GAVA (tuned sector)" (gava_lab.reporting.claims)
base_overrides: [experiment=gava_sumo, task_name=visual_sector, "model.name='GAVA (tuned sector)'"]
trial_overrides: [test=false]
objective: val/rmse_5s
direction: minimize
n_trials: 24
sampler: {_target_: optuna.samplers.TPESampler, seed: 0, n_startup_trials: 8}
pruner: {_target_: optuna.pruners.MedianPruner, n_startup_trials: 6, n_warmup_steps: 0}
enqueue:
  - model.net.visual_matrix.speed_thresholds_kmh: "[30,60,90]"
    model.net.visual_matrix.central_radii_m: "[30,50,70,90]"
    model.net.visual_matrix.fringe_weight: 0.6
    model.net.visual_matrix.peripheral_weight: 0.3
    model.net.vision.nearby_radius_m: 10.0
search_space:
  model.net.visual_matrix.speed_thresholds_kmh: {type: categorical, choices: ["[30,60,90]", "[20,50,80]", "[40,70,100]"]}
  model.net.visual_matrix.central_radii_m: {type: categorical, choices: ["[30,50,70,90]", "[20,40,60,80]", "[40,60,80,100]"]}
  model.net.visual_matrix.fringe_weight: {type: float, low: 0.2, high: 1.0}
  model.net.visual_matrix.peripheral_weight: {type: float, low: 0.0, high: 0.8}
  model.net.vision.nearby_radius_m: {type: float, low: 5.0, high: 20.0}
