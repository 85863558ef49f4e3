evaluation:
  raw_root: ${globals:raw_root}
  seed: 7
  workers: 2                     # processes scoring patches and frames (on Dask: the cluster's workers)
  proposed_method: patch_pix2pix
  method_order: [night_input, histogram_matching, clahe, gamma_clahe, global_pix2pix, todaygan, patch_pix2pix]
  # ORB suited to 128-px patches: OpenCV's default 31-px border and patch would leave only the
  # centre 66 px usable; a 12-px border, 12-px patch, lower FAST threshold and fewer levels keep
  # most of the patch. OpenCV's defaults are scored too (default_orb_* columns).
  orb: {nfeatures: 500, scaleFactor: 1.2, nlevels: 4, edgeThreshold: 12, patchSize: 12, fastThreshold: 10}
  frame_orb: {nfeatures: 2000, scaleFactor: 1.2, nlevels: 8, edgeThreshold: 19, patchSize: 19, fastThreshold: 10}
  # Local features counted beside the thesis's ORB (whose columns stay as they are): `orb`, always
  # listed, then names of mapping.features.CONFS, each matched with its own extractor and matcher
  # and verified as ORB's are (columns <name>_ransac_inliers, _aligned_matches, _matches,
  # _keypoints_query, and for patches the chance floor <name>_chance_*). Not free on 2 cores
  # (benchmarks/evaluation_feature_cost.py, CPU-s): aliked_lightglue adds 1.9 a test patch at 256
  # keypoints (ORB's own: 0.46) and 14.0 a 640x512 frame at 1,024 (ORB's: 0.7) - about 1,700 on
  # conf/base (199 patch scorings, 94 frames) beside the evaluation's 141 today; aliked_nn_fast
  # (320 px, nearest neighbours) adds 1.0 a patch at 256 and 2.6 a frame at 512, about 450 here
  # (the evaluation x3), so conf/base keeps ORB alone; conf/quality adds aliked_nn_fast (about
  # 2,400 on its 1,144 patch scorings and 491 frames; aliked_lightglue would be about 9,100).
  features: [orb]
  feature_overrides:             # settings over every listed configuration, per scale
    patches: {max_keypoints: 256}  # a 128-px patch: one per 64 px², 5x a 640x512 frame's 1,024
    frames: null                 # none: mapping.features.CONFS's own (1,024 for the learned ones)
  frame_feature_border_px: 8     # learned keypoints this near the blanked border are dropped
  tolerance_px: 3.0              # a verified patch match lands within this of the same position
  frame_tolerance_px: 4.0
  ransac_threshold_px: 3.0
  bootstrap_samples: 2000
  grid_rows: 6
  thesis_reported:               # the thesis's Table 3 (ORB matching points, 50 test patches)
    night_input: 20.8
    global_pix2pix: 100.2
    todaygan: 40.4
    patch_pix2pix: 110.8
