# refused: search_space.model.optimizer.lr: Optuna samples a log scale without a step
study_name: bad
base_overrides: [simulation=tiny]
search_space:
  model.optimizer.lr: {type: float, low: 1.0e-4, high: 3.0e-3, log: true, step: 1.0e-4}
