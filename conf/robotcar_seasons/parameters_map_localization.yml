map_localization:
  run:
    queries:
      day_traversals: []         # the other conditions are query sets of their own (query_sets: [night, dusk, ...])
      split: null                # every query gets a pose: the submission lists them all
      stride: 1
    localize:
      retrievals: [global]       # the queries have no GPS fix and no true pose (the server holds it)
  submission:
    names: robotcar_seasons      # <camera>/<file>, as visuallocalization.net takes RobotCar's poses
