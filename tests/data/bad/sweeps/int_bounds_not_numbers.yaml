# refused: search_space.model.net.vision.n_layers: low must be an integer, got 'one'
study_name: bad
base_overrides: [simulation=tiny]
search_space:
  model.net.vision.n_layers: {type: int, low: one, high: 3}
