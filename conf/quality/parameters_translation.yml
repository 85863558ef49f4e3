# Quality profile: results that mean something on CPU (the whole run < 90 min). Measured on the shared
# 2-core machine (1 torch thread, CPU time): patch pix2pix ngf 32 batch 4 ~0.5 s/step (1,000 patches, 6 epochs
# ~13 min), global ngf 32 at 320x256 ~0.67 s/step (4 epochs ~3.5 min), ToDayGAN 160x128 ~0.43 s/step
# (4 x 150 steps ~4.5 min).
translation:
  data:
    max_frame_pairs: 150
  methods:
    patch_pix2pix:
      ngf: 32
      ndf: 32
      n_epochs: 3
      n_epochs_decay: 3
      batch_size: 4
    global_pix2pix:
      ngf: 32
      ndf: 32
      n_epochs: 2
      n_epochs_decay: 2
    todaygan:
      n_blocks: 6
      n_epochs: 2
      n_epochs_decay: 2
      steps_per_epoch: 150
