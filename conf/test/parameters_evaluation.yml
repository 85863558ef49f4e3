# The tiny drive: the learned counts are scored too (so the path runs end to end), with few
# keypoints on its 128-px patches and 160x128 frames to keep the run short.
evaluation:
  features: [orb, aliked_lightglue]
  feature_overrides:
    patches: {max_keypoints: 64}
    frames: {max_keypoints: 128}
