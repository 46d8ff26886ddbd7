# CS-LSTM (Deo & Trivedi, CVPR-W 2018) on the shared LightningModule, loss and metrics.
# Published training: Adam lr 1e-3, batch 128, clip 10 (trainer default), MSE pre-training for
# 5 epochs then NLL + CE for 3; for that schedule add
#   model.loss.pretrain_epochs=5 trainer.max_epochs=8
defaults:
  - net: cslstm
  - predictor   # after the net: its net.n_lon follows data.lon_classes
  - _self_

name: CS-LSTM
