# Tiny models and one or two epochs, for the tests and the end-to-end run.
translation:
  progress: false
  methods:
    patch_pix2pix:
      image_size: 32            # conf/test patches.patch_size
      ngf: 4
      ndf: 4
      n_epochs: 1
      n_epochs_decay: 1
      batch_size: 8
      num_threads: 1
    global_pix2pix:
      frame_size: [32, 32]
      ngf: 4
      ndf: 4
      n_epochs: 1
      n_epochs_decay: 1
      batch_size: 4
      num_threads: 1
    todaygan:
      frame_size: [32, 32]
      ngf: 4
      ndf: 4
      n_blocks: 2
      n_layers_d: 3
      n_outputs_d: 2
      n_epochs: 1
      n_epochs_decay: 1
      steps_per_epoch: 4
      pool_size: 4
      num_threads: 1
  data:
    max_frame_pairs: 4
    max_unpaired_frames: 4
    max_test_frames: 2
