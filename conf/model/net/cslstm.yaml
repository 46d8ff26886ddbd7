# CS-LSTM (Deo & Trivedi, CVPR-W 2018): gava_lab.models.cslstm.CSLSTM. Defaults are the public
# conv-social-pooling hyper-parameters; see docs/baselines.md.
_target_: gava_lab.models.cslstm.CSLSTM
in_features: ${len:${data.features}}
detection_area: ${preprocessing.detection_area}  # the store's neighbourhood
n_lon: 2
use_maneuvers: true     # false: the uni-modal CS-LSTM (no maneuver heads, one trajectory)
position_only: true     # the public code encodes x, y only; false: every data.features column
input_embedding: 32
encoder_size: 64
dyn_embedding: 32
decoder_size: 128
conv_channels: 64       # 3x3 convolution
conv_3x1_channels: 16   # 3x1 convolution, then max pool (2, 1): 16 x 5 = 80 social features
leaky_slope: 0.1
