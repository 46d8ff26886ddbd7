# @package _global_
# Table II, GAVA (+NVM): node features = visual-matrix output plus the unfiltered interaction output.
defaults:
  - override /model: gava
  - override /model/net/node_features: filtered_plus_raw

task_name: table2_nvm
model:
  name: GAVA (+NVM)
report:
  table: 2
  order: 2   # place among the table's rows (Table II: the paper's column order)
