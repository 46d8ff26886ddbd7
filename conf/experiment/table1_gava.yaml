# @package _global_
# Table I, GAVA (Liao et al. 2024), the main job: gava-lab train [experiment=table1_gava]; also
# Table II's full model (one run serves both tables)
defaults:
  - override /model: gava

task_name: table1_gava
report:
  tables: {1: 0, 2: 3}
