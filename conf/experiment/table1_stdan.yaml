# @package _global_
# Table I, STDAN (Chen et al. 2022): gava-lab train experiment=table1_stdan
defaults:
  - override /model: stdan

task_name: table1_stdan
model:
  name: STDAN
report:
  tables: {1: 1}
