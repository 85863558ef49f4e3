map_localization:
  run:
    queries:
      day_traversals: []         # the other conditions are query sets of their own (query_sets: [night, dusk, ...])
