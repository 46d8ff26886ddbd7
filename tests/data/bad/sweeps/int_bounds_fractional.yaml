# refused: search_space.model.net.vision.n_layers: high must be an integer, got 2.5
study_name: bad
base_overrides: [simulation=tiny]
search_space:
  model.net.vision.n_layers: {type: int, low: 1, high: 2.5}
