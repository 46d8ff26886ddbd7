# @package _global_
# Table I, CS-LSTM(M): CS-LSTM with the maneuver-based decoder (HighD/MoCAD rows of Table I).
defaults:
  - override /model: cslstm

task_name: table1_cslstm_m
model:
  name: CS-LSTM(M)
  net:
    use_maneuvers: true
report:
  tables: {1: 3}
