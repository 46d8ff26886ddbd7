# @package _global_
# Table I, S-LSTM (fully connected social pooling, uni-modal as compared by Deo & Trivedi 2018).
defaults:
  - override /model: slstm

task_name: table1_slstm
model:
  name: S-LSTM
  net:
    use_maneuvers: false
report:
  tables: {1: 4}
