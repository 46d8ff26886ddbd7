# S-LSTM (fully connected social pooling, as compared by Deo & Trivedi 2018), trained as CS-LSTM:
# Adam lr 1e-3, MSE pre-training then NLL + CE (published: model.loss.pretrain_epochs=5
# trainer.max_epochs=8). The default keeps GAVA's 1 pre-training epoch for the short trainer.
defaults:
  - net: slstm
  - output_form: kinematic_prior   # or published (Table I "as published")
  - _self_

_target_: gava_lab.models.lit.TrajectoryPredictor
name: S-LSTM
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
