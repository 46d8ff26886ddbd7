# Node features from each vehicle's own speed, acceleration and lateral speed (the quantities the
# interaction module compares between vehicles), no pairwise matrices. With use_neighbours=true this
# is GAVA (-pairwise); -IaM also sets use_neighbours=false (experiment/table2_no_iam).
_target_: gava_lab.modules.interaction.OwnHistoryNodeEncoder
embed_features: 32
hidden_size: 32  # the same node feature size as the full interaction module
dt: 0.2
speed_scale: 5.0
accel_scale: 1.0
lateral_speed_scale: 0.5
maneuver_window: 5
