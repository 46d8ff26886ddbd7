# The GAVA network (gava_lab.models.gava.GAVA). GAVA builds each part from its sub-config and
# adds the shared sizes (in_features/feature_names, d_model, n_heads, dropout, n_lon) itself,
# hence _recursive_: false. Swap parts with group overrides, e.g. (from the app root)
#   model/net/interaction=own_history use_neighbours=false   (-IaM; without use_neighbours: -pairwise)
#   model/net/visual_matrix=uniform             (-VM)
#   model/net/node_features=filtered_plus_raw   (+NVM)
# See docs/model.md.
defaults:
  - interaction: gava
  - visual_matrix: adaptive
  - node_features: filtered
  - _self_

_target_: gava_lab.models.gava.GAVA
_recursive_: false
in_features: ${len:${data.features}}
feature_names: ${data.features}
d_model: 64
n_heads: 4
dropout: 0.1
n_lon: 2  # 2: normal/braking (CS-LSTM labels); 3: + accelerating (STDAN labels)
scene_group_size: 32  # speed only: the vision and priority modules run on groups of similar scenes

context:
  _target_: gava_lab.modules.context.ContextAwareModule
  embed_features: 32
  n_automation_types: 0  # 3 embeds human/ACC/CACC (the automation batch keys) into each state

vision:
  _target_: gava_lab.modules.vision.VisionAwareModule
  n_layers: 2
  nearby_radius_m: 10.0
  nearby_boost: 2.0

priority:
  _target_: gava_lab.modules.priority.PriorityAwareModule
  n_layers: 1
  ff_factor: 2
  decoder_size: 64

# the store's neighbourhood (conf/preprocessing/detection_area); false = the target alone (-IaM)
detection_area: ${preprocessing.detection_area}
use_neighbours: true
