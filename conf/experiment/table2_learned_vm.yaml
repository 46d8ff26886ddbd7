# @package _global_
# GAVA with a learned visual sector (not in the paper): radius and half-angle as smooth functions
# of speed, initialised at the paper's sectors and trained; read it with
# gava_lab.reporting.sector.learned_visual_matrix(run_dir) or notebook 01.
defaults:
  - override /model: gava
  - override /model/net/visual_matrix: learned

task_name: table2_learned_vm
model:
  name: GAVA (learned VM)
report:
  table: 2
  order: 5   # ours, after the paper's columns (no reported values)
