map_localization:
  run:
    queries:
      day_traversals: [day]      # Aachen's day queries (day_time_queries_with_intrinsics.txt): the day control
      split: null                # every query gets a pose: the submission lists them all
      stride: 1
    localize:
      retrievals: [global]       # the queries have no GPS fix and no true pose (the server holds it)
  submission:
    names: aachen_v1_1           # <file>, as visuallocalization.net takes Aachen's poses
