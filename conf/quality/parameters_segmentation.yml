# Quality profile: the demo recipe trained 5x longer (the recipe of docs/results/segmentation_curve.md,
# where night traffic-sign AP50 rose 0.05 -> 0.39 from 300 to 600 iterations); later pipelines read the
# predicted instances.
segmentation:
  source: predicted
  models:
    detector:
      train:
        epochs: 20              # 1,000 iterations of 4 crops: ~21 min on two free cores (1.29 s each)
        steps_per_epoch: 50
