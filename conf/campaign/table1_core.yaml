# Issue 19, campaign 1: Table I core on the default simulated data (30% AV penetration), 3 seeds,
# at the campaign budget (conf/budget/campaign.yaml: 2,000 steps, validation every 500 steps on
# 10,240 samples, no early stopping), each tested on the whole test split beside constant
# velocity. Table II's GAVA column is this campaign's gava runs (table2_core trains the variants).
#   gava-lab campaign table1_core [--workers 2] [--status]
root: results/table1_core
seeds: [1, 2, 3]
serves: [table1, table2]   # Table II's GAVA column is this campaign's gava runs
overrides:
  - +budget=campaign
experiments:
  gava: [experiment=table1_gava]
  stdan: [experiment=table1_stdan]   # its recipe at this budget: conf/budget/model/campaign_stdan.yaml
  cslstm: [experiment=table1_cslstm]
  slstm: [experiment=table1_slstm]
