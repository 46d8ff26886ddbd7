# Issue 18: the accuracy evidence for model.net.interaction.time_stride=2 (D at every second
# history step, which halves the interaction module's cost; a different model, so an option
# until this shows its accuracy within the spread of two seeds). GAVA at the demo budget (the
# defaults: 500 steps, the whole test split), seeds 1-2, with and without the option.
#   gava-lab campaign time_stride [--workers 2] [--status]
root: results/time_stride
seeds: [1, 2]
serves: []
overrides: []
experiments:
  gava: [experiment=table1_gava]
  gava_stride2: [experiment=table1_gava, model.net.interaction.time_stride=2]
