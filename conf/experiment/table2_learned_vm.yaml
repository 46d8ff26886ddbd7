# @package _global_
# GAVA with a learned visual sector (not in the paper): radius and half-angle as smooth functions
# of speed, initialised at the paper's sectors and trained; read it with
# gava_lab.reporting.runinfo.learned_visual_matrix(run_dir), metrics.json's learned_sector,
# gava-lab curves <run> (over training) or notebook 01.
defaults:
  - override /model: gava
  - override /model/net/visual_matrix: learned

task_name: table2_learned_vm
model:
  name: GAVA (learned VM)
  # Conditioned to move (issue 17): its 8 parameters get 10x the learning rate (Adam then moves a
  # radius by ~10 cm a step), and the angle edge is 20 degrees wide instead of 10, so that about
  # twice as many neighbours pass gradient to the half-angle.
  lr_scales: {net.vision.visual_matrix: 10}
  net:
    visual_matrix:
      edge_deg: 20.0
report:
  tables: {2: 5}
