# refused: search_space.model.optimizer.lr: unknown keys \['lgo'\]; a float entry takes
study_name: bad
base_overrides: [simulation=tiny]
search_space:
  model.optimizer.lr: {type: float, low: 1.0e-4, high: 3.0e-3, lgo: true}
