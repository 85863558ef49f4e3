pairing:
  n_features: 500
  radius_m: 15.0
  min_inliers: 10
  eval: {max_distance_m: 3.0}    # the test drive's frames are 2 m apart: one frame of tolerance
