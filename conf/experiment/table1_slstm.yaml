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
  table: 1
  order: 4   # place among the table's rows (Table II: the paper's column order)
