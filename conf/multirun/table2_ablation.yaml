# @package _global_
# Table II over seeds: every experiment of Table II (report.tables in conf/experiment/: GAVA,
# -IaM, -VM, +NVM; ours: -pairwise, learned VM), 3 seeds each. Its GAVA is table1_gava, the run
# of Table I: `gava-lab campaign` trains it once for both tables.
#   gava-lab train -m +multirun=table2_ablation [hydra/launcher=joblib_local]
hydra:
  sweeper:
    params:
      experiment: ${table_experiments:2}
      seed: 1,2,3
