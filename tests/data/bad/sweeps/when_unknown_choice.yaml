# refused: search_space.model.net.visual_matrix.fringe_weight: when: model/net/visual_matrix='adaptve' is none of its choices
study_name: bad
base_overrides: [simulation=tiny]
search_space:
  model/net/visual_matrix: {type: categorical, choices: [adaptive, uniform]}
  model.net.visual_matrix.fringe_weight: {type: float, low: 0.2, high: 1.0, when: {model/net/visual_matrix: adaptve}}
