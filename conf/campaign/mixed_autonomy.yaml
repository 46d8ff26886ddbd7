# Issue 19, campaign 3: GAVA and GAVA (-VM) on traffic simulated at 0% and 60% AV penetration
# (each its own SUMO run and sample store), 3 seeds, at the campaign budget; 30% is the default
# data (table1_core's gava, table2_core's no_vm). Every run's metrics.json holds its error by the
# target's automation type and speed bin.
#   gava-lab campaign mixed_autonomy [--workers 2] [--status]
root: results/mixed_autonomy
seeds: [1, 2, 3]
serves: [av_penetration]   # the multirun preset it replaces on the default data
overrides:
  - +budget=campaign
experiments:
  gava_av0.0: [experiment=table1_gava, simulation.vehicles.av_penetration=0.0]
  gava_av0.6: [experiment=table1_gava, simulation.vehicles.av_penetration=0.6]
  no_vm_av0.0: [experiment=table2_no_vm, simulation.vehicles.av_penetration=0.0]
  no_vm_av0.6: [experiment=table2_no_vm, simulation.vehicles.av_penetration=0.6]
