# The study's values (Cimarelli et al.), for a GPU: batch 64, random 224 crops (central crop for
# testing), ResNetV2-152 (torchvision resnet152 stands in) and GoogLeNet, Adam 1e-4, plain linear
# output. The study does not state its epoch count; set epochs to your budget. It initialised the
# backbones from ImageNet: put local torchvision weights under `checkpoints` (nothing is downloaded).
localization:
  frames:
    test_stride: 1
  regressor:
    backbones: [resnet152, googlenet]
    checkpoints: {}            # e.g. {resnet152: data/06_models/imagenet/resnet152.pth}
    num_threads: null
    model:
      init_output_to_mean_pose: false
      scale_output_to_training_spread: false
    input:
      resize_height: 256
      crop: 224
    train:
      epochs: 200
      batch_size: 64
      steps_per_epoch: null
    eval:
      batch_size: 64
  evaluation:
    bootstrap:
      n_boot: 10000
  saliency:
    frames: 4
    n_steps: 40
    nt_samples: 35
    internal_batch_size: 140
