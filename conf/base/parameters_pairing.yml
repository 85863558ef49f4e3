# Pairing: every night frame with the frame of the reference day traversal at the same place.
pairing:
  raw_root: ${globals:raw_root}  # where the frame index's paths are
  reference_traversal: null      # null: the first day traversal of the frame index
  camera: null                   # null: every camera (set one for stereo rigs)
  radius_m: 20.0                 # GPS candidates within this distance of the night fix
  max_candidates: 60
  max_heading_diff_deg: 45.0     # null: ignore headings
  retrieval_k: 20                # no GPS: this many day frames by global descriptor
  neighbour_frames: 1            # best-ranked candidate unverified: try its day-sequence neighbours
  min_inliers: 12                # RANSAC inliers for 'verified'
  ratio: 0.85                    # Lowe's ratio test
  ransac_px: 4.0                 # reprojection threshold, working-image pixels
  ransac_method: usac            # usac (OpenCV USAC, fast) | ransac (classic) | magsac
  n_features: 3000               # ORB keypoints per frame (night frames need many: 1,500 verified 74 %, 3,000 93 %)
  max_side: 640                  # frames are scaled down to this longer side for ORB
  clahe_clip: 3.0
  clahe_tiles: 8
  descriptor_size: [128, 96]     # global descriptor: HOG of the frame resized to this (w, h)
  descriptor_cell: 8
  cache_size: 256                # day frames whose ORB features are kept
  verify:
    features: orb_clahe          # orb_clahe: ORB (n_features, max_side, clahe_*) on CLAHE frames; or a
                                 # mapping.features configuration (extractor and matcher), e.g. aliked_lightglue:
                                 # the real Aachen night frame, 7-9 inliers with ORB, 74-216 with it
  eval: {max_distance_m: 2.0, max_angle_deg: 10.0}
