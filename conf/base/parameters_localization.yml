# Pose regression with and without masking of dynamic objects (the masking study). Demo sizes:
# 112 px crops of frames resized to 128 px height, resnet18, a few epochs (two trainings, UT and
# MT, shared by the four combinations and both test traversals). conf/paper has the study's values.
localization:
  image_root: ${globals:raw_root}      # frame_index paths are relative to it (Cambridge: its scene folder)
  frames:                             # which frames: select_pose_frames
    train_traversals: [day_1]
    test_traversals: [day_2, night_1]    # revisits of the same places
    test_stride: 2                       # every n-th test frame (1: all); the two test traversals share the models
  regressor:                          # the models: training, inference, saliency and the night test
    backbones: [resnet18]                # googlenet | resnet18 | resnet34 | resnet50 | resnet152 (stands in for ResNetV2-152)
    checkpoints: {}                      # backbone -> local torchvision weights (.pth), loaded with weights_only=True
    device: auto                         # auto: cuda when available, else cpu
    num_threads: 1                       # torch CPU threads in these nodes (null: torch's default = all cores);
                                         # 1 is ~4x faster than 2 when other processes share the 2 cores
    checkpoint_dir: ${globals:data_root}/06_models/localization/checkpoints
    resume: true                         # a rerun of the same configuration continues after the last epoch
    progress: true
    seed: 0
    model:
      fc_units: 2048
      dropout: 0.12
      bn_momentum: 0.01                  # PyTorch momentum = 1 - TensorFlow's 0.99
      init_output_to_mean_pose: true     # output = mean training pose + scale * Linear(h): starts at the baseline
      scale_output_to_training_spread: true   # scale = std of the training poses per output (floors below);
                                         # false: scale 1, the study's plain layer (needs many more steps)
      min_position_scale: 1.0            # metres
      min_rotation_scale: 0.05           # quaternion components
    input:
      resize_height: 128
      crop: 112                          # random crop for training, central crop for testing
    train:
      epochs: 5
      batch_size: 16
      steps_per_epoch: 8                 # null: one pass over the training frames per epoch
      lr: 1.0e-4
      betas: [0.9, 0.999]
      s_x: 0.6                           # initial learned log-variance weights of the homoscedastic loss
      s_q: 0.2
      bn_recalibration_batches: 20       # after training: BatchNorm statistics averaged over this many
                                         # training batches (momentum 0.01 has not converged in a short run)
    eval:
      batch_size: 32
  baselines:
    descriptor_size: [16, 12]          # nearest-neighbour descriptor: the frame shrunk to this (w, h)
  evaluation:                         # error tables and figures
    seed: 0                            # the bootstrap's
    bootstrap:
      n_boot: 1000
      confidence: 0.95
    thresholds: [[0.25, 2.0], [0.5, 5.0], [5.0, 10.0]]   # (m, deg) of the public day/night benchmarks
  saliency:
    frames: 1                          # test frames explained, spread over the traversal below
    traversal: day_2
    targets: [position, rotation]
    n_steps: 8                         # the study: 40 (conf/quality, conf/paper); fewer keep the demo short
    nt_samples: 4                      # the study: 35
    noise_fraction: 0.1                # SmoothGrad sigma = 10 % of the input range
    internal_batch_size: 16
  night:
    day_traversal: day_2               # reference: its frames nearest the night frames tested
    night_traversal: night_1
    methods: null                      # translation methods to evaluate; null: all in converted_frames
