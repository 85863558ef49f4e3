# Quality: results that mean something on CPU (the 600 m drive, frames ~1 m apart), each of the two
# regressors trains ~10 min on a shared 2-core CPU; the study's saliency settings.
localization:
  frames:
    test_stride: 1
  regressor:
    train:
      epochs: 12
      batch_size: 16
      steps_per_epoch: null    # one pass over the ~600 training frames per epoch (38 steps)
  evaluation:
    bootstrap:
      n_boot: 2000
  saliency:
    frames: 2
    n_steps: 40
    nt_samples: 35
    internal_batch_size: 70
