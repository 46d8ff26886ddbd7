# refused: not a YAML sweep file \(line 4, column 3: expected .,. or .}., but got .].\)$
study_name: bad
search_space: {model.net.dropout: {type: float, low: 0.0, high: 0.3}
  ]]
