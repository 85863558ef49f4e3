# 160x128 frames hold ~100 SIFT keypoints: a small map, one process. The learned map keeps 128
# ALIKED keypoints a frame (LightGlue's cost grows with their square): 459 points from 31 frames,
# about 12 CPU-s against SIFT's 2 (torch and the weights load in 4.5 of them).
mapping:
  features:
    - sift
    - aliked_lightglue: {base: aliked_lightglue, max_keypoints: 128}
  build:
    min_points: 50
    workers: 1
    progress: false
