# Issue 33's open question: how much of GAVA's 1 s accuracy on `imperfect` is its two-sided
# smoothing's (a written position holds up to 0.9 s of the future)? GAVA and GAVA (-VM) trained and
# tested on `imperfect_causal` (the same traffic measured on past frames only), seed 1, at the
# campaign budget, beside `results/imperfect/*/seed1` trained on the two-sided measurement.
# One seed: a check of the size of the effect, labelled as such, not a table row.
#   gava-lab campaign imperfect_causal [--workers 2] [--status]
root: results/imperfect_causal
seeds: [1]
serves: []
overrides:
  - +budget=campaign
  - simulation=imperfect_causal
experiments:
  gava: [experiment=table1_gava]
  no_vm: [experiment=table2_no_vm]
