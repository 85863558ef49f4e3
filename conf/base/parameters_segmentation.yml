# Mask R-CNN (torchvision) trained from scratch on the synthetic drive. The recipe that learns on CPU:
# GroupNorm backbone, AdamW with warm-up, anchors matched to the objects' pixel sizes, and training
# on full-resolution crops centred on objects (inference runs on whole frames).
segmentation:
  raw_root: ${globals:raw_root}
  source: ground_truth          # instances later pipelines read: predicted | ground_truth. The demo's
                                # detector trains for ~5 min and is too weak to mask with (see its AP in
                                # segmentation_metrics.json); conf/quality uses predicted.
  device: auto                  # auto: cuda when available, else cpu
  checkpoint_dir: ${globals:data_root}/06_models/segmentation/checkpoints
  resume: true                  # a rerun with the same configuration continues from the last epoch
  progress: true
  models:
    detector:                   # one model for both roles: static semantic and dynamic classes
      name: detector
      classes: [traffic_sign, street_lamp, car, person, bicycle]
      score_threshold: 0.6      # instances table keeps detections above it (the thesis's minimum confidence)
      eval_split: test
      eval_every: {day: 4, night: 2}   # every n-th test frame per condition (neighbours are near-copies)
      eval_batch_size: 2        # frames per forward pass in evaluation and inference
      inference:                # test-time settings over the trained model (null: its own, in model
                                # below); they change no weight, so a change here retrains nothing
        rpn_pre_nms_top_n: null   # proposals per FPN level before the RPN's NMS
        rpn_post_nms_top_n: null  # proposals kept after it: the box head's work per frame
        detections_per_img: null  # detections kept after the box head: the mask head's work
      model:
        backbone: resnet18
        norm: group             # group | batch (trainable) | frozen_batch (only with pretrained weights)
        trainable_layers: 5
        fpn_channels: 128
        representation_size: 512
        mask_head_layers: 4
        mask_head_channels: 128
        min_size: 512           # frames are 640x512: no resize
        max_size: 640
        anchor_sizes: [16, 32, 64, 128, 256]
        aspect_ratios: [0.5, 1.0, 2.0]
        rpn_post_nms_top_n_train: 500
        box_batch_size_per_image: 128
        rpn_pre_nms_top_n_test: 1000
        rpn_post_nms_top_n_test: 500
        box_detections_per_img: 100
        box_score_thresh: 0.05  # low for mAP; score_threshold filters the instances table
        pretrained_weights: null   # local torchvision checkpoint (.pth), loaded with weights_only=True
        pretrained_label_set: null # coco: pretrained_weights is torchvision's COCO maskrcnn_resnet50_fpn,
                                   # used as it is for inference (no labels needed; person, bicycle,
                                   # car, and the stop sign as traffic_sign); the settings above are unused
        coco_version: v1           # v1 | v2 (maskrcnn_resnet50_fpn_v2), with pretrained_label_set: coco
      train:
        epochs: 4
        steps_per_epoch: 50     # an epoch is this many batches (null: one pass over the train frames)
        batch_size: 4
        optimizer: adamw        # adamw | sgd (momentum below; the thesis's choice with COCO weights)
        lr: 3.0e-4
        momentum: 0.9
        weight_decay: 1.0e-4
        warmup_steps: 100
        schedule: constant      # constant | cosine | step
        grad_clip: 10.0
        hflip: 0.5
        crop: [256, 256]        # training windows at full detail; null: whole frames
        object_bias: 0.75       # share of windows centred on an instance
        seed: 0
