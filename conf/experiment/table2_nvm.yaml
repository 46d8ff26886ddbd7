# @package _global_
# Table II, GAVA (+NVM): node features = visual-matrix output plus the unfiltered interaction output.
defaults:
  - override /model: gava
  - override /model/net/node_features: filtered_plus_raw

task_name: table2_nvm
model:
  name: GAVA (+NVM)
report:
  tables: {2: 2}
