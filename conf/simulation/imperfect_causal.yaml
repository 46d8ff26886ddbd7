# The imperfect-human scenario measured as an online tracker in a vehicle would (issue 33's open
# question): the same noise, smoothed on past frames only, speeds and accelerations from backward
# differences, so that no written row depends on a later true position. The two-sided smoothing
# of `imperfect` (as real data sets smooth) puts up to 0.9 s of the future into every history.
# The widths are those of a grid that minimise the RMS error of the measured speed against SUMO's
# true speed of the human drivers, then of the acceleration (benchmarks/measurement_errors.py
# --grid; docs/simulation.md, "Causal measurement"): the same widths as `imperfect` would make
# one-sided speeds 5 times as noisy.
defaults:
  - imperfect
  - _self_

name: imperfect_causal
measurement:
  causal: true
  smoothing:
    position_s: 0.7
    speed_s: 0.5
    acceleration_s: 2.0
