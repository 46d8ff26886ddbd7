# @package _global_
# Table II over seeds: every table2_* experiment (GAVA, -IaM, -VM, +NVM; ours: -pairwise, learned VM), 3
# seeds each.
#   gava-lab train -m +multirun=table2_ablation [hydra/launcher=joblib_local]
hydra:
  sweeper:
    params:
      experiment: glob(table2_*)
      seed: 1,2,3
