# refused: search_space.model.net.dropout: low=0.3 is above high=0.1
study_name: bad
base_overrides: [simulation=tiny]
search_space:
  model.net.dropout: {type: float, low: 0.3, high: 0.1}
