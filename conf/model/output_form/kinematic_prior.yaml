# @package model
# Means are offsets from a constant-velocity rollout of the target's own history, in units of 10 m
# (docs/model.md, "Output parametrisation"): our default for every learned model.
kinematic_prior: true
output_scale: 10.0
