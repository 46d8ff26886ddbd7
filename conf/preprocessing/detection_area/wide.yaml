# GAVA's detection area: two lanes either side, 30 cells of 15 ft (137 m) ahead, 7 (32 m) behind,
# so that the fringe of the largest visual sector (1.5 x 90 m = 135 m ahead) holds vehicles.
name: wide
lanes_each_side: 2
cells_behind: 7
cells_ahead: 30
cell_m: 4.572
