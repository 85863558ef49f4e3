# The 3-D map of the reference day traversal (hloc's triangulation with known poses, on pycolmap).
mapping:
  raw_root: ${globals:raw_root}  # where the frame index's paths are
  traversal: day_1               # the reference traversal the map is built from
  stride: 1                      # every n-th frame of it
  features: [sift, aliked_nn_fast]    # one map per configuration: names in night_pipeline.mapping.features.CONFS
                                      # (or {folder name: a CONFS name or a dict with base and overrides});
                                      # aliked_nn_fast: ALIKED at 320 px, 512 keypoints, nearest neighbours, about
                                      # 2.6 min wall over SIFT's map and queries on 2 cores (aliked_lightglue, in
                                      # conf/quality: 15+; benchmarks/results/feature_cost.json "variants")
  build:
    matcher: {ratio: 0.8, mutual: true}
    pairs:                       # map pairs from the known poses
      max_distance_m: 4.0
      max_angle_deg: 30.0
      max_pairs_per_frame: 4
      min_distance_m: 0.5        # closer frames give too small a triangulation angle
    max_epipolar_px: 4.0         # matches farther from the known epipolar line are dropped
    triangulation: {min_angle_deg: 1.5, max_reprojection_px: 4.0}
    min_points: 500              # fewer 3-D points stop the run
    workers: 2                   # processes for features and matching
    progress: true
  sfm:                           # a map traversal whose frames lack poses: a map from its images alone
    enabled: true                # false: mapping is left out for such a drive (the stage plan says why)
    # exhaustive (n^2 pairs) | sequential (each frame with the next `overlap` by name) | retrieval
    # (its `num` nearest by global descriptor). Synthetic day drive: retrieval 10 registers 41 of 41
    # frames over 40 m (0.09 m median error), 20 of 20 over 20 m (0.03 m); retrieval 5: 23 of 41;
    # sequential 10: 0.04 m on the 40 m, but 1.2 m on the 20 m stretch (it breaks at the turn)
    pairs: {method: retrieval, overlap: 10, num: 10}
    verification: {max_error_px: 4.0, min_inliers: 15}  # pycolmap's two-view geometry
    refine_intrinsics: false     # cameras.json's camera kept as given
    align_max_error_m: 10.0      # GPS fixes: RANSAC's inlier distance (frames' own poses: least squares)
    min_registered: 3            # fewer registered frames: mapping left out, saying how many
    mapper: null                 # pycolmap.IncrementalPipelineOptions (or .mapper) attributes, e.g. {min_model_size: 3}
    num_threads: 1               # COLMAP's; 1 with the seed: the same map every run
    seed: 0
