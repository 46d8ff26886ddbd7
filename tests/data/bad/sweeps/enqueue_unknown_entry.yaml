# refused: enqueue\[0\]: model.optimizer.lr is no entry of the search space
study_name: bad
base_overrides: [simulation=tiny]
enqueue:
  - {model.net.dropout: 0.1, model.optimizer.lr: 0.001}
search_space:
  model.net.dropout: {type: float, low: 0.0, high: 0.3}
