# @package _global_
# Table I over seeds: every table1_* experiment (GAVA and the baselines) on the selected
# dataset, 3 seeds each.
#   gava-lab train -m +multirun=table1_models [dataset=ngsim_us101 'dataset.paths=[...]']
hydra:
  sweeper:
    params:
      experiment: glob(table1_*)
      seed: 1,2,3
