# Night-to-day translation (issue 6): the thesis's patch pix2pix and the methods it is compared with.
# Every method is a plug-in of night_pipeline.translation (registry names below); `enabled` picks the ones
# the pipeline runs. A block with a `method` key is a named variant: that method as configured here, with
# the block's keys over it (e.g. `pix2pix_jitter: {method: patch_pix2pix, load_size: 142}`).
# conf/base: a demo-sized generator and few epochs (CPU); conf/quality: results that mean something on
# CPU; conf/paper: the thesis's values (a GPU).
translation:
  device: auto                  # auto: cuda when available, else cpu
  seed: 2019
  progress: true
  checkpoint_dir: ${globals:data_root}/06_models/translation/checkpoints   # one sub-folder per method
  enabled: [patch_pix2pix, global_pix2pix, todaygan, histogram_matching, clahe, gamma_clahe]
  # Only what differs from each method's defaults (its DEFAULTS, e.g. PatchPix2Pix.DEFAULTS: the
  # reference implementations' values); the profiles change these and add their own.
  methods:
    patch_pix2pix:              # the proposed method: paired 128-px traffic-sign patches
      image_size: 128           # must equal patches.patch_size; U-Net depth follows it (7 for 128)
      ngf: 16                   # thesis 64
      ndf: 16                   # thesis 64
      n_epochs: 3               # at the base rate (thesis 200)
      n_epochs_decay: 3         # linear decay, every epoch's rate > 0 (thesis 200)
      batch_size: 4             # thesis 1
    global_pix2pix:             # the same model family on whole aligned frames
      frame_size: [320, 256]    # [width, height]; 640x512 frames resized to it; multiples of 2^depth
      ngf: 16
      ndf: 16
      n_epochs: 2
      n_epochs_decay: 2
      batch_size: 2
    todaygan:                   # unpaired: night and day frames, no pairs needed
      frame_size: [160, 128]    # [width, height]; multiples of 4
      ngf: 16
      ndf: 16
      n_blocks: 4               # residual blocks, split encoder/decoder (ToDayGAN 9)
      n_epochs: 2
      n_epochs_decay: 2
      steps_per_epoch: 60       # frames drawn at random per epoch (null: all, max(night, day) per epoch)
    histogram_matching: {}      # fit_mode cdf: the pooled night histogram matched to the pooled day one
    clahe: {}                   # clip_limit 2.0, 8x8 tiles
    gamma_clahe: {}             # gamma 0.5, then CLAHE as above
  # where the pipeline finds its data (night_pipeline.pipelines.translation)
  raw_root: ${globals:raw_root}
  data:
    max_frame_pairs: 120         # aligned frame pairs for global pix2pix (thesis 1,200)
    max_unpaired_frames: 150     # frames per domain for the unpaired model (thesis 10,000)
    max_test_frames: 40          # night test frames converted whole, besides those with test patches
    min_training_images: 4       # a learned method with fewer night training images is left out (logged)
