# The base of the trained models (model/{gava,cslstm,slstm,stdan}.yaml extend it): the shared
# LightningModule, output parametrisation, optimiser, loss schedule and metrics. A model config
# names its network (net: ...) and what differs.
# The output form (kinematic_prior, output_scale) is the group model/output_form:
# kinematic_prior (default) or published (Table I "as published"; docs/model.md).
defaults:
  - output_form: kinematic_prior
  - scheduler: none   # model/scheduler: none, exponential or cosine
  - _self_

_target_: gava_lab.models.lit.TrajectoryPredictor
name: ???
net:
  n_lon: ${data.lon_classes}
optimizer:
  _target_: torch.optim.Adam
  _partial_: true
  lr: 0.001
  weight_decay: 0.0
lr_scales: {}   # module path -> learning-rate factor, e.g. {net.vision.visual_matrix: 10}
scheduler_monitor: val/rmse_5s
scheduler_interval: epoch   # or step
# MSE pre-training, then NLL + maneuver cross-entropy (CS-LSTM's schedule). One pre-training
# epoch so that the short default trainer reaches the NLL phase; the published schedules are in
# each model's comment.
# The training recipe's other settings are the group recipe/ (conf/recipe/, docs/training.md).
loss:
  pretrain_epochs: 1
  teacher_forcing: true
  ce_weight: 1.0
  pretrain_ce: false   # true: the cross-entropy in the MSE phase too
  mse_weight: 0.0      # > 0: that much of the MSE kept beside the NLL
  ce_balance: 0.0      # > 0: class weights freq^-ce_balance in the cross-entropy
  mixture_nll: null    # the NLL of the whole mixture (null: exactly when not teacher forcing)
metrics: ${metrics}
