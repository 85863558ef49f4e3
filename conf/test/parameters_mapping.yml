# 160x128 frames hold ~100 SIFT keypoints: a small map, one process.
mapping:
  build:
    min_points: 50
    workers: 1
    progress: false
