# Issue 19, campaign 2: Table II core, the GAVA variants at the campaign budget, 3 seeds. The
# full model's column is table1_core's gava runs (one config, trained once).
#   gava-lab campaign table2_core [--workers 2] [--status]
root: results/table2_core
seeds: [1, 2, 3]
serves: [table2]
overrides:
  - +budget=campaign
experiments:
  no_iam: [experiment=table2_no_iam]
  no_vm: [experiment=table2_no_vm]
  nvm: [experiment=table2_nvm]
