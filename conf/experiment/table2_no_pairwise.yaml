# @package _global_
# GAVA (-pairwise), not a row of the paper: the neighbours stay in the scene (context attention,
# visual matrix, graph, priority encoder), but node features come from each vehicle's own speed,
# acceleration and lateral speed instead of the pairwise interaction matrices A_vel, A_acc, A_man.
defaults:
  - override /model: gava
  - override /model/net/interaction: own_history

task_name: table2_no_pairwise
model:
  name: GAVA (-pairwise)
report:
  tables: {2: 4}
