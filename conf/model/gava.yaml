# GAVA (Liao et al., ICRA 2024) trained as CS-LSTM/STDAN are: MSE pre-training, then NLL + CE.
defaults:
  - predictor
  - net: gava
  - _self_

name: GAVA
