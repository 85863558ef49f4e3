map_localization:
  run:
    queries:
      day_traversals: [day]      # Aachen's day queries (day_time_queries_with_intrinsics.txt): the day control
