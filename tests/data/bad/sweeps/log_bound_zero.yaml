# refused: search_space.model.optimizer.lr: log: true needs low > 0, got low=0
study_name: bad
base_overrides: [simulation=tiny]
search_space:
  model.optimizer.lr: {type: float, low: 0, high: 3.0e-3, log: true}
