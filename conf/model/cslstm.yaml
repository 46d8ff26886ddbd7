# CS-LSTM (Deo & Trivedi, CVPR-W 2018) on the shared LightningModule, loss and metrics.
# Published training: Adam lr 1e-3, batch 128, clip 10 (trainer default), MSE pre-training for
# 5 epochs then NLL + CE for 3; for that schedule add
#   model.loss.pretrain_epochs=5 trainer.max_epochs=8
# The default keeps GAVA's 1 pre-training epoch so the short default trainer reaches the NLL phase.
defaults:
  - net: cslstm
  - output_form: kinematic_prior   # or published (Table I "as published")
  - _self_

_target_: gava_lab.models.lit.TrajectoryPredictor
name: CS-LSTM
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
