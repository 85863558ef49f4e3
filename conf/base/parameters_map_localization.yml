# Day and night test frames localized against the day map (hloc's localize_sfm, on pycolmap).
map_localization:
  run:
    raw_root: ${globals:raw_root}
    queries:
      features: null               # null: the map's own (mapping.build.features)
      day_traversals: [day_2]      # the day control: the method must work by day
      stride: 3                    # every 3rd query frame per traversal (the demo stays under 4 minutes)
      split: test                  # the data split's frames queried (null: every frame, as a benchmark needs)
      methods: null                # translation methods (null: every method in converted_frames)
      baselines:                   # feature-level baselines that convert nothing: name -> features
        sift_dark: sift_dark       #   SIFT with a quarter of the contrast threshold
      composites:                  # CLAHE frame with the proposed method's converted sign patches pasted in
        night → clahe + patch_pix2pix signs: {frame: clahe, patches: patch_pix2pix}
    localize:
      k: 10                        # map frames retrieved per query (hloc: 20-50; conf/quality 20; 10 keeps the demo's budget)
      retrievals: [gps_prior, global, oracle]  # gps_prior: map frames nearest the query's own GPS fix (a vehicle's
                                   # prior; a frame without a fix fails it: no_gps_fix); global: HOG over the whole
                                   # map (no GPS); oracle: nearest by true position (retrieval's share of failures)
      match: {ratio: 0.8, mutual: true}
      pose: {max_error_px: 12.0, min_matches: 12, min_inliers: 12}
      workers: 2
      progress: true
  evaluation:
    thresholds: [[0.25, 2.0], [0.5, 5.0], [5.0, 10.0]]   # (m, deg) of Aachen Day-Night / RobotCar Seasons
    comparison_threshold: [0.5, 5.0]
    references: [night as is, night → clahe]              # paired comparisons, fixed in advance
    feature_reference: sift                               # every other map's rows against the SIFT map's (same input, frames)
    n_boot: 1000
    confidence: 0.95
    seed: 0
  submission:                    # the benchmark's pose files (08_reporting/<protocol>/map_localization_poses/)
    names: null                  # null: queries named by frame id; a benchmark layout (aachen_v1_1,
                                 # robotcar_seasons): as that benchmark's server names them
