# @package model
# As the papers publish their models: the network predicts the positions themselves (no
# constant-velocity prior). output_scale only reads the last layer in units of 10 m, a
# reparametrisation that changes no function the network can represent.
kinematic_prior: false
output_scale: 10.0
