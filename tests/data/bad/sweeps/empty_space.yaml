# refused: search_space: no entry takes two values \(empty, one choice or low = high\)
study_name: bad
base_overrides: [simulation=tiny]
search_space: {}
