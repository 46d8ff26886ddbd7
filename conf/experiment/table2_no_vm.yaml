# @package _global_
# Table II, GAVA (-VM): no visual matrix (uniform attention over the field of view).
defaults:
  - override /model: gava
  - override /model/net/visual_matrix: uniform

task_name: table2_no_vm
model:
  name: GAVA (-VM)
report:
  tables: {2: 1}
