# Interaction-aware module: pairwise A_vel, A_acc, A_man -> 1x1 conv -> 3x3 conv -> GRU.
_target_: gava_lab.modules.interaction.InteractionAwareModule
conv_channels: 16
hidden_size: 32       # GRU state = node feature size fed to the GAT (null: d_model)
time_stride: 1        # build D at every history step (2: every other step, ending at the present)
dt: 0.2               # s between history steps (5 Hz)
speed_scale: 5.0      # m/s, divides velocity differences
accel_scale: 1.0      # m/s^2, divides acceleration differences and sets the braking/accelerating state
lateral_speed_scale: 0.5  # m/s, sets the lateral-motion state
maneuver_window: 5    # steps over which the lateral speed is measured (1 s)
# what adjacent rows of D are for the 3 x 3 kernel: lane_rank (follower and leader in the lane,
# whatever the gap) or cell (the 4.57 m cells behind and ahead, nearly always empty)
adjacency: lane_rank
# speed only (the same numbers): rows of D computed densely in up to row_groups groups of
# similar scene size, when a batch has at least min_group_rows rows (scenes x history steps) a group
row_groups: 8
min_group_rows: 256
