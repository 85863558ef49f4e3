# Quality profile: the demo recipe trained 7.5x longer (the recipe of docs/results/segmentation_curve.md);
# later pipelines read the predicted instances.
segmentation:
  source: predicted
  models:
    detector:
      train:
        epochs: 30              # 1,500 iterations of 4 crops: about 30 min on two free cores (~1.2 s each)
        steps_per_epoch: 50
