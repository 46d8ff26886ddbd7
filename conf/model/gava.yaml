# GAVA (Liao et al., ICRA 2024); its training recipe (loss schedule, clip) is the group recipe/ (conf/recipe/).
defaults:
  - net: gava
  - predictor   # after the net: its net.n_lon follows data.lon_classes
  - _self_

name: GAVA
