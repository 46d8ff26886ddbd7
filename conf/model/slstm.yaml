# S-LSTM (fully connected social pooling, as compared by Deo & Trivedi 2018), trained as CS-LSTM:
# Adam lr 1e-3, MSE pre-training then NLL + CE (published: model.loss.pretrain_epochs=5
# trainer.max_epochs=8).
defaults:
  - net: slstm
  - predictor   # after the net: its net.n_lon follows data.lon_classes
  - _self_

name: S-LSTM
