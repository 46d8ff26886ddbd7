# Issue 19, campaign 4: the rows run "as the budget allows", in the issue's order, 3 seeds each at
# the campaign budget on the default data. Until a row has runs, the tables and results/README.md
# list it as not run. Its two speed-threshold rows are replaced by the visual-sector study and its
# confirmation (sweeps/visual_sector.yaml, conf/campaign/sector_confirm.yaml).
#   gava-lab campaign tables_extra [--workers 2] [--status]
root: results/tables_extra
seeds: [1, 2, 3]
serves: [table1, table2, table1_published]
overrides:
  - +budget=campaign
experiments:
  no_pairwise: [experiment=table2_no_pairwise]
  learned_vm: [experiment=table2_learned_vm]
  cslstm_m: [experiment=table1_cslstm_m]
  gava_published: [experiment=table1_gava, model/output_form=published]
  stdan_published: [experiment=table1_stdan, model/output_form=published]
  cslstm_published: [experiment=table1_cslstm, model/output_form=published]
