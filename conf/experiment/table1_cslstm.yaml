# @package _global_
# Table I, CS-LSTM (Deo & Trivedi 2018), the uni-modal variant: gava-lab train experiment=table1_cslstm
defaults:
  - override /model: cslstm

task_name: table1_cslstm
model:
  name: CS-LSTM
  net:
    use_maneuvers: false
report:
  tables: {1: 2}
