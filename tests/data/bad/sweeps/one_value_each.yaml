# refused: search_space: no entry takes two values
study_name: bad
base_overrides: [simulation=tiny]
search_space:
  model.net.dropout: {type: float, low: 0.1, high: 0.1}
  model/net/visual_matrix: {type: categorical, choices: [adaptive]}
