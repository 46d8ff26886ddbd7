# STDAN (Chen et al., IEEE T-ITS 2022) on the shared LightningModule, loss and metrics.
# Published training: Adam lr 5e-4, learning rate x 0.6 every epoch, batch 128, clip 10, MSE
# pre-training for 6 of 20 epochs; for that schedule add
#   model.loss.pretrain_epochs=6 trainer.max_epochs=20 data.lon_classes=3
# The default keeps GAVA's 1 pre-training epoch so the short default trainer reaches the NLL phase.
defaults:
  - net: stdan
  - output_form: kinematic_prior   # or published (Table I "as published")
  - _self_

_target_: gava_lab.models.lit.TrajectoryPredictor
name: STDAN
net:
  n_lon: ${data.lon_classes}
optimizer:
  _target_: torch.optim.Adam
  _partial_: true
  lr: 0.0005
  weight_decay: 0.0
scheduler:
  _target_: torch.optim.lr_scheduler.ExponentialLR
  _partial_: true
  gamma: 0.6
scheduler_monitor: val/rmse_5s
loss:
  pretrain_epochs: 1
  teacher_forcing: true
  ce_weight: 1.0
metrics: ${metrics}
