# refused: overrides: test: expected true or false, got 'maybe'
study_name: bad
base_overrides: [simulation=tiny, test=maybe]
search_space:
  model.net.dropout: {type: float, low: 0.0, high: 0.3}
