map_localization:
  run:
    queries:
      stride: 1
    localize:
      k: 5                         # the test map holds ~30 frames, 2 m apart
      pose: {max_error_px: 8.0, min_matches: 8, min_inliers: 8}
      workers: 1
      progress: false
  evaluation:
    n_boot: 50
