# Issue 33: GAVA, GAVA (-VM) and STDAN on the imperfect-human scenario (conf/simulation/imperfect.yaml:
# lane-keeping wander, perception errors, video-tracking noise and smoothing; 30% ACC/CACC vehicles),
# 3 seeds, at the campaign budget, each tested on the whole test split of that scenario beside
# constant velocity. Its own setting in the tables (the data differ from table1_core's).
#   gava-lab campaign imperfect [--workers 2] [--status]
root: results/imperfect
seeds: [1, 2, 3]
serves: [imperfect]
overrides:
  - +budget=campaign
  - simulation=imperfect
experiments:
  gava: [experiment=table1_gava]
  no_vm: [experiment=table2_no_vm]
  stdan: [experiment=table1_stdan]   # its recipe at this budget: conf/budget/model/campaign_stdan.yaml
