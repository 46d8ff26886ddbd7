# @package _global_
# Table II, full model (the same run as table1_gava): gava-lab train experiment=table2_gava
defaults:
  - table1_gava

task_name: table2_gava
report:
  table: 2
  order: 3   # place among the table's rows (Table II: the paper's column order)
