# @package _global_
# Table II, GAVA (-IaM): "solely on each vehicle's independent historical data" (the paper's
# ablation list). The scene is the target alone (use_neighbours: false): no neighbour reaches the
# context attention, the graph or the priority encoder; node features from the target's own speed,
# acceleration and lateral speed. GAVA without the pairwise matrices only: table2_no_pairwise.
defaults:
  - override /model: gava
  - override /model/net/interaction: own_history

task_name: table2_no_iam
model:
  name: GAVA (-IaM)
  net:
    use_neighbours: false
report:
  tables: {2: 0}
