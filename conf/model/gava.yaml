# GAVA (Liao et al., ICRA 2024) trained as CS-LSTM/STDAN are: MSE pre-training, then NLL + CE.
defaults:
  - net: gava
  - predictor   # after the net: its net.n_lon follows data.lon_classes
  - _self_

name: GAVA
