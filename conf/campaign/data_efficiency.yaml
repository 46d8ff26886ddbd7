# Issue 35, item 4: does the visual matrix help most when data is scarce? GAVA and GAVA (-VM) on
# 5% and 20% of the default data's training vehicles (data.train_fraction: a permutation of the
# training vehicles drawn with the run's seed, so that for each seed the 5% are inside the 20%),
# 3 seeds, the campaign budget (the same 2,000 steps of 128 as the 100% runs of table1_core and
# table2_core, which are the third share: the 5% share's ~140 full batches are passed over again
# within each 500-step epoch, data.min_epoch_batches), each tested on the whole default test split.
#   gava-lab campaign data_efficiency [--workers 2] [--status]
root: results/data_efficiency
seeds: [1, 2, 3]
serves: []
overrides:
  - +budget=campaign
  - data.min_epoch_batches=500
experiments:
  gava_5pct: [experiment=table1_gava, data.train_fraction=0.05]
  no_vm_5pct: [experiment=table2_no_vm, data.train_fraction=0.05]
  gava_20pct: [experiment=table1_gava, data.train_fraction=0.2]
  no_vm_20pct: [experiment=table2_no_vm, data.train_fraction=0.2]
