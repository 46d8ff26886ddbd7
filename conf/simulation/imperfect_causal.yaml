# The imperfect-human scenario measured as an online tracker in a vehicle would (issue 33's open
# question): the same noise and smoothing widths on past frames only, speeds and accelerations
# from backward differences, so that no written row depends on a later true position. The
# two-sided smoothing of `imperfect` (as real data sets smooth) puts up to 0.9 s of the future
# into every history (docs/simulation.md, "Causal measurement").
defaults:
  - imperfect
  - _self_

name: imperfect_causal
measurement:
  causal: true
