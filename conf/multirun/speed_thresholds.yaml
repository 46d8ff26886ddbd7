# @package _global_
# GAVA under three sets of visual-sector speed thresholds (km/h), 3 seeds each.
#   gava-lab train -m +multirun=speed_thresholds
hydra:
  sweeper:
    params:
      experiment: table1_gava
      model.net.visual_matrix.speed_thresholds_kmh: "[20,50,80],[30,60,90],[40,70,100]"
      seed: 1,2,3
