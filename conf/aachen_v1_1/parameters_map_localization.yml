map_localization:
  run:
    queries:
      day_traversals: []         # Aachen's day queries are a query set of their own (query_sets: [night, day])
