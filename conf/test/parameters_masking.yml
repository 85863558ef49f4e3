masking:
  min_score: 0.0
