# refused: search_space.model/net/visual_matrix=adaptiv: model/net/visual_matrix=adaptiv: no such config in model/net/visual_matrix/; available: adaptive, learned, uniform
study_name: bad
base_overrides: [simulation=tiny]
search_space:
  model/net/visual_matrix: {type: categorical, choices: [uniform, adaptiv]}
