# refused: n_trials: expected an integer >= 1, got 0
study_name: bad
base_overrides: [simulation=tiny]
n_trials: 0
search_space:
  model.net.dropout: {type: float, low: 0.0, high: 0.3}
