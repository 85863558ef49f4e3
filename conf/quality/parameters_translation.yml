# Quality profile: results that mean something on CPU (the whole run < 90 min).
translation:
  methods:
    patch_pix2pix:
      ngf: 32
      ndf: 32
      n_epochs: 10
      n_epochs_decay: 10
      batch_size: 4
    global_pix2pix:
      ngf: 32
      ndf: 32
      n_epochs: 6
      n_epochs_decay: 6
    todaygan:
      frame_size: [320, 256]
      ngf: 32
      ndf: 32
      n_blocks: 6
      n_epochs: 4
      n_epochs_decay: 4
      steps_per_epoch: 300
