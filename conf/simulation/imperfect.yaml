# Issue 33: the default highway with human drivers who steer and see imperfectly, recorded the way a
# video-tracking data set records traffic (docs/simulation.md, "Imperfect human drivers").
# Automated vehicles (ACC, CACC) stay exact: no lcSigma, no driver state. Each part has its own
# switch; `simulation=imperfect simulation.vehicles.av_penetration=0.6` composes as for default.
defaults:
  - default
  - _self_

name: imperfect
lane_change:
  lateral_resolution_m: 0.4   # SUMO's sublane model SL2015 (lcSigma acts only there)

humans:
  lateral_wander:             # lane-keeping wander of human drivers
    enabled: true
    lc_sigma: 0.5             # SL2015 lcSigma (SUMO default 0: exact lane keeping)
  perception:                 # SUMO's driver state device on human vTypes (SUMO defaults in docs)
    enabled: true
    driverstate:
      initialAwareness: 0.6   # SUMO default 1.0 = no perception error

measurement:                  # video-tracking noise, then the smoothing real data sets apply
  enabled: true
  seed: 7                     # the noise's own seed (SUMO's is simulation.seed)
  position_noise:
    longitudinal_m: 0.3
    lateral_m: 0.1
  smoothing:                  # symmetric exponential moving average widths (Thiemann et al. 2008),
    position_s: 0.3           # chosen against the real I-80 minute's congested statistics
    speed_s: 0.2              # (docs/simulation.md, "Checked against real rows")
    acceleration_s: 0.2
