# refused: expected a mapping of sweep settings \(study_name, search_space, ...\), got list
- study_name: bad
