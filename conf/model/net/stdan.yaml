# STDAN (Chen et al., IEEE T-ITS 2022): gava_lab.models.stdan.STDAN = GAVA's context-aware module
# + GAVA's maneuver generator. Defaults from the public xbchen82/stdan config; see docs/baselines.md.
_target_: gava_lab.models.stdan.STDAN
in_features: ${len:${data.features}}
detection_area: ${preprocessing.detection_area}  # the store's neighbourhood
n_lon: 2                # the public code uses 3 on NGSIM (data.lon_classes=3)
d_model: 64
n_heads: 4
dropout: 0.0
embed_features: 32
decoder_size: 64
n_automation_types: 0   # 3 embeds human/ACC/CACC into each state (mixed-traffic data)
