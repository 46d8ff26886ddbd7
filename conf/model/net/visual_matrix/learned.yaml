# A learned visual sector: radius and half-angle as smooth (piecewise-linear) functions of speed,
# initialised at the hand-set sectors (the paper's 30 m / 90 deg at low and 90 m / 45 deg at high
# speed), soft field edges so that they train. monotone: true forces r up and theta down with speed.
_target_: gava_lab.modules.vision.LearnedVisualMatrix
knot_speeds_kmh: [15.0, 45.0, 75.0, 105.0]
central_radii_m: [30.0, 50.0, 70.0, 90.0]
central_half_angles_deg: [90.0, 75.0, 60.0, 45.0]
monotone: false
edge_m: 5.0
edge_deg: 10.0
radius_unit_m: 10.0   # radii are learned in units of 10 m (Adam steps of ~lr x 10 m)
fringe_radius_factor: 1.5
fringe_extra_half_angle_deg: 30.0
central_weight: 1.0
fringe_weight: 0.6
peripheral_weight: 0.3
