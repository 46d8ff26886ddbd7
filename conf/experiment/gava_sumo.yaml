# @package _global_
# GAVA on the default simulated SUMO data (AV-penetration study, sweeps):
#   gava-lab train experiment=gava_sumo
defaults:
  - table1_gava
  - override /dataset: sumo

task_name: gava_sumo
report:
  tables: null   # not a table row (replaces table1_gava's)
