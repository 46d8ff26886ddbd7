# GAVA (Liao et al., ICRA 2024) trained as CS-LSTM/STDAN are: MSE pre-training, then NLL + CE.
defaults:
  - net: gava
  - output_form: kinematic_prior   # or published (Table I "as published")
  - _self_

_target_: gava_lab.models.lit.TrajectoryPredictor
name: GAVA
net:
  n_lon: ${data.lon_classes}
optimizer:
  _target_: torch.optim.Adam
  _partial_: true
  lr: 0.001
  weight_decay: 0.0
scheduler: null
scheduler_monitor: val/rmse_5s
loss:
  pretrain_epochs: 1
  teacher_forcing: true
  ce_weight: 1.0
metrics: ${metrics}
