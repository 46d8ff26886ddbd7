# STDAN (Chen et al., IEEE T-ITS 2022) on the shared LightningModule, loss and metrics.
# Published training: Adam lr 5e-4, learning rate x 0.6 every epoch, batch 128, clip 10, MSE
# pre-training for 6 of 20 epochs; for that schedule add
#   model.loss.pretrain_epochs=6 trainer.max_epochs=20 data.lon_classes=3
defaults:
  - net: stdan
  - predictor   # after the net: its net.n_lon follows data.lon_classes
  - override scheduler: exponential
  - _self_

name: STDAN
optimizer:
  lr: 0.0005
