# @package _global_
# Table I over seeds: every experiment of Table I (report.tables in conf/experiment/: GAVA and the
# baselines) on the selected dataset, 3 seeds each.
#   gava-lab train -m +multirun=table1_models [dataset=ngsim_us101 'dataset.paths=[...]']
hydra:
  sweeper:
    params:
      experiment: ${table_experiments:1}
      seed: 1,2,3
