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
  methods:
    patch_pix2pix:              # the proposed method: paired 128-px traffic-sign patches
      image_size: 128           # must equal patches.patch_size; U-Net depth follows it (7 for 128)
      channels: 1
      depth: null               # null: log2(image_size)
      ngf: 16                   # thesis 64
      ndf: 16                   # thesis 64
      n_layers_d: 3             # 70x70 PatchGAN
      use_dropout: true
      lambda_l1: 100.0
      lr: 0.0002
      beta1: 0.5
      n_epochs: 3               # at the base rate (thesis 200)
      n_epochs_decay: 3         # linear decay, every epoch's rate > 0 (thesis 200)
      batch_size: 4             # thesis 1
      load_size: null           # null: no rescaling of the crops (thesis); e.g. 142 for resize-and-crop jitter
      flip: true
      inference_mode: eval      # eval | train (pix2pix paper: dropout on at test time; seeded either way)
      inference_batch_size: 32
      channels_last: false      # slower on CPU (benchmarks/pix2pix_step.py)
      fused_adam: true
      num_threads: null         # torch threads during fit/convert; null: torch's default
    global_pix2pix:             # the same model family on whole aligned frames
      frame_size: [320, 256]    # [width, height]; 640x512 frames resized to it; multiples of 2^depth
      fit_mode: resize          # resize | pad
      depth: null               # null: most down-samplings the size allows (6 for 320x256), capped by max_depth
      max_depth: 8
      channels: 1
      ngf: 16
      ndf: 16
      n_layers_d: 3
      use_dropout: true
      lambda_l1: 100.0
      lr: 0.0002
      beta1: 0.5
      n_epochs: 2
      n_epochs_decay: 2
      batch_size: 2
      load_size: null
      flip: true
      inference_mode: eval
      inference_batch_size: 4
      channels_last: false
      fused_adam: true
      num_threads: null
    todaygan:                   # unpaired: night and day frames, no pairs needed
      frame_size: [160, 128]    # [width, height]; multiples of 4
      channels: 1
      ngf: 16
      ndf: 16
      n_blocks: 4               # residual blocks, split encoder/decoder (ToDayGAN 9)
      n_layers_d: 4
      n_outputs_d: 3
      lambda_cycle: 10.0
      pool_size: 50
      lr: 0.0002
      beta1: 0.5
      n_epochs: 2
      n_epochs_decay: 2
      batch_size: 1
      steps_per_epoch: 60       # frames drawn at random per epoch (null: all, max(night, day) per epoch)
      flip: true
      inference_batch_size: 4
      num_threads: null
    histogram_matching:
      fit_mode: cdf             # cdf: match the pooled night histogram to the pooled day one | least_squares
    clahe:
      clip_limit: 2.0
      tile_grid_size: [8, 8]
    gamma_clahe:
      gamma: 0.5                # < 1 brightens dark levels
      clip_limit: 2.0
      tile_grid_size: [8, 8]
  # where the pipeline finds its data (night_pipeline.pipelines.translation)
  raw_root: ${globals:raw_root}
  data:
    max_frame_pairs: 120         # aligned frame pairs for global pix2pix (thesis 1,200)
    max_unpaired_frames: 150     # frames per domain for the unpaired model (thesis 10,000)
    max_test_frames: 40          # night test frames converted whole, besides those with test patches
    min_training_images: 4       # a learned method with fewer night training images is left out (logged)
