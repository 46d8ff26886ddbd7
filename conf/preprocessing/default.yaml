# Sample extraction as CS-LSTM's preprocess_data.m (frames at 10 Hz, lengths in metres).
# The neighbourhood is a config group: preprocessing/detection_area=cslstm (the peers' 13 x 3 grid,
# needed for .mat export) or wide (default: reaches GAVA's largest visual sector); see
# gava_lab.data.grid.
defaults:
  - detection_area: wide
  - _self_

t_h: 30            # history frames: 3 s
t_f: 50            # future frames: 5 s
d_s: 2             # downsampling: 5 Hz, 16 history steps with the present, 25 future steps
lat_window: 40     # lateral maneuver: lane 4 s ahead and behind
lon_future: 50     # longitudinal maneuver: mean speed over the next 5 s ...
lon_past: 30       # ... against the past 3 s
braking_ratio: 0.8
accelerating_ratio: 1.25   # STDAN's 3-class variant (data.lon_classes=3)
split: vehicle_id   # or rows (STDAN: consecutive rows, tracks shared; see docs/usage.md "Splits"), or test_only
                    # (every vehicle in test: gava-lab eval's default for files given at eval time)
split_fractions: [0.7, 0.1, 0.2]
