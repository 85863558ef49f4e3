# Quality profile: the same recipe trained ~8x longer; later pipelines read the predicted instances.
segmentation:
  source: predicted
  models:
    detector:
      train:
        epochs: 30              # 1,500 iterations of 4 crops: about 30-35 min on 2 free cores
        steps_per_epoch: 50
        schedule: step          # lr / 10 for the last quarter
        step_milestones: [0.75]
