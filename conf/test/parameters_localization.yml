# Tiny sizes for the end-to-end test (frames are 160x128): one short epoch.
localization:
  frames:
    test_stride: 1
  regressor:
    progress: false
    num_threads: 1
    model:
      fc_units: 32
    input:
      resize_height: 64
      crop: 48
    train:
      epochs: 1
      batch_size: 4
      steps_per_epoch: 2
    eval:
      batch_size: 16
  evaluation:
    bootstrap:
      n_boot: 50
  saliency:
    frames: 1
    n_steps: 4
    nt_samples: 2
    internal_batch_size: 8
