# @package _global_
# Table I, GAVA (Liao et al. 2024), the main job: gava-lab train [experiment=table1_gava]
defaults:
  - override /model: gava

task_name: table1_gava
report:
  table: 1
  order: 0   # place among the table's rows (Table II: the paper's column order)
