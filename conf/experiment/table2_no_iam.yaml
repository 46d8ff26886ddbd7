# @package _global_
# Table II, GAVA (-IaM): no Interaction-aware module; each vehicle's own history only.
defaults:
  - override /model: gava
  - override /model/net/interaction: own_history

task_name: table2_no_iam
model:
  name: GAVA (-IaM)
report:
  table: 2
  order: 0   # place among the table's rows (Table II: the paper's column order)
