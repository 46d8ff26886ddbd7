# refused: overrides: \+no_such_key=1: no setting no_such_key exists and nothing reads it
study_name: bad
base_overrides: [simulation=tiny]
trial_overrides: [+no_such_key=1]
search_space:
  model.net.dropout: {type: float, low: 0.0, high: 0.3}
