# refused: search_space.model.optimizer.lr=1e\+30: model.optimizer.lr: expected a number in \(0, 1\], got 1e\+30
study_name: bad
base_overrides: [simulation=tiny]
search_space:
  model.optimizer.lr: {type: float, low: 1.0e-4, high: 1.0e+30, log: true}
