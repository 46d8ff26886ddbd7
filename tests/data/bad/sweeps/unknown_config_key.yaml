# refused: search_space.model.optimizer.lrr=0.0001: model.optimizer.lrr: no such setting
study_name: bad
base_overrides: [simulation=tiny]
search_space:
  model.optimizer.lrr: {type: float, low: 1.0e-4, high: 3.0e-3, log: true}
