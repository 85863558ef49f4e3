# The thesis's hyper-parameters (Table 2: pix2pix, 128x128 crops, 1 channel in and out, lr 0.0002,
# 200 epochs at that rate and 200 with linear decay, 1,000 training patches), for a GPU. Values the thesis
# does not give are the reference implementations' defaults.
translation:
  device: auto
  data:
    max_frame_pairs: 1200       # the thesis's global pix2pix training set
    max_unpaired_frames: 10000  # the thesis's ToDayGAN training set
  methods:
    patch_pix2pix:
      image_size: 128
      ngf: 64
      ndf: 64
      n_epochs: 200
      n_epochs_decay: 200
      batch_size: 1
      load_size: null           # no rescaling of the 128-px crops
    global_pix2pix:             # trained on 1,200 whole-frame pairs in the thesis
      frame_size: [640, 512]    # native frames (depth 7)
      ngf: 64
      ndf: 64
      n_epochs: 200
      n_epochs_decay: 200
      batch_size: 1
    todaygan:                   # trained on 10,000 unpaired frames in the thesis; ToDayGAN defaults
      frame_size: [640, 512]
      ngf: 64
      ndf: 64
      n_blocks: 9
      n_layers_d: 4
      n_epochs: 100
      n_epochs_decay: 100
      batch_size: 1
      steps_per_epoch: null
