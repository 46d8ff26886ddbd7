# CS-LSTM's grid (Deo & Trivedi 2018): 13 cells of 15 ft over +-90 ft, one lane either side (13 x 3).
# The layout of the peers' .mat files and of their social pooling.
name: cslstm
lanes_each_side: 1
cells_behind: 6
cells_ahead: 6
cell_m: 4.572
