# @package _global_
# Table II over seeds: GAVA, its -IaM, -VM, +NVM variants, and two of ours (-pairwise, learned
# visual sector), 3 seeds each (18 runs).
#   gava-lab train -m +multirun=table2_ablation [hydra/launcher=joblib_local]
hydra:
  sweeper:
    params:
      experiment: table2_gava,table2_no_iam,table2_no_vm,table2_nvm,table2_no_pairwise,table2_learned_vm
      seed: 1,2,3
