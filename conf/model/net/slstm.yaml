# S-LSTM-style fully connected social pooling with CS-LSTM's encoder/decoder
# (gava_lab.models.slstm.SLSTM); see docs/baselines.md.
_target_: gava_lab.models.slstm.SLSTM
in_features: ${len:${data.features}}
detection_area: ${preprocessing.detection_area}  # the store's neighbourhood
n_lon: 2
use_maneuvers: true     # false: uni-modal (no maneuver heads, one trajectory)
position_only: true     # x, y only, as CS-LSTM's public code; false: every data.features column
input_embedding: 32
encoder_size: 64
dyn_embedding: 32
decoder_size: 128
social_embedding: 80    # Linear(G * 64 -> 80) over the G cells of the grid
leaky_slope: 0.1
