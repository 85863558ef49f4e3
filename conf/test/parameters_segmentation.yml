# Tiny frames (160x128) and a tiny model: two training iterations, for the end-to-end test.
segmentation:
  source: ground_truth
  progress: false
  models:
    detector:
      eval_batch_size: 4
      model:
        fpn_channels: 16
        representation_size: 32
        mask_head_layers: 1
        mask_head_channels: 16
        min_size: 128
        max_size: 160
        anchor_sizes: [8, 16, 32, 64, 128]
        rpn_post_nms_top_n_train: 64
        box_batch_size_per_image: 32
        rpn_pre_nms_top_n_test: 100
        rpn_post_nms_top_n_test: 50
        box_detections_per_img: 20
      train:
        epochs: 1
        steps_per_epoch: 2
        batch_size: 2
        warmup_steps: 1
        crop: null
