# Issue 35, item 5: the best trial of the visual-sector study (sweeps/visual_sector.yaml, committed
# under results/optuna/visual_sector/, whose exported experiment config this campaign reads) at the
# campaign budget on the default data, 3 seeds. GAVA's default sector is table1_core's gava runs
# (the same budget, data and seeds), so the claims ledger pairs the two by seed ("the paper's
# thresholds are as good as the best found"). Run it once the study has its 24 trials (notebook 05
# and the export's header say "n of 24"); before the study there is nothing to read.
#   gava-lab sweep sweeps/visual_sector.yaml --workers 2
#   gava-lab campaign sector_confirm [--workers 2] [--status]
root: results/sector_confirm
seeds: [1, 2, 3]
serves: []
overrides:
  - +budget=campaign
searchpath: [results/optuna/visual_sector/conf]
experiments:
  tuned: [experiment=best/visual_sector]
