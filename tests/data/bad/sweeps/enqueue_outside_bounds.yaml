# refused: enqueue\[0\]: model.net.dropout=0.5 lies outside \[0.0, 0.3\]
study_name: bad
base_overrides: [simulation=tiny]
enqueue:
  - {model.net.dropout: 0.5}
search_space:
  model.net.dropout: {type: float, low: 0.0, high: 0.3}
