# The seeds' configuration (for a GPU): two models under their own namespaces, which the `paper`
# pipeline instantiates: kedro run --env paper --pipeline paper.
segmentation:
  source: predicted
  models:
    semantic:                   # the thesis: street lamps and traffic signs, ResNet-101, lr 0.01,
      name: semantic            # "90 epochs" of 1,000 steps (Matterport's default), images 800-1,024 px
      classes: [traffic_sign, street_lamp]
      score_threshold: 0.6
      eval_split: test
      eval_batch_size: 2
      model:
        backbone: resnet101
        norm: group             # no COCO weights here; with a local checkpoint use frozen_batch
        trainable_layers: 5
        fpn_channels: 256
        representation_size: 1024
        mask_head_layers: 4
        mask_head_channels: 256
        min_size: 800
        max_size: 1024
        anchor_sizes: [16, 32, 64, 128, 256]
        aspect_ratios: [0.5, 1.0, 2.0]
        rpn_post_nms_top_n_train: 2000
        box_batch_size_per_image: 512
        rpn_pre_nms_top_n_test: 1000
        rpn_post_nms_top_n_test: 1000
        box_detections_per_img: 100
        box_score_thresh: 0.05
        pretrained_weights: null
      train:
        epochs: 90
        steps_per_epoch: 1000
        batch_size: 2
        optimizer: sgd
        lr: 0.01
        momentum: 0.9
        weight_decay: 1.0e-4
        warmup_steps: 500
        schedule: step
        step_milestones: [0.75]
        grad_clip: 10.0
        hflip: 0.5
        crop: null
        object_bias: 0.75
        seed: 0
    dynamic:                    # the masking study: a COCO-trained Mask R-CNN (a user's local checkpoint,
      name: dynamic             # e.g. torchvision's maskrcnn_resnet50_fpn weights), used as it is
      classes: ["person", "bicycle", "car", "motorcycle", "airplane", "bus", "train", "truck", "boat", "traffic light", "fire hydrant", "N/A", "stop sign", "parking meter", "bench", "bird", "cat", "dog", "horse", "sheep", "cow", "elephant", "bear", "zebra", "giraffe", "N/A", "backpack", "umbrella", "N/A", "N/A", "handbag", "tie", "suitcase", "frisbee", "skis", "snowboard", "sports ball", "kite", "baseball bat", "baseball glove", "skateboard", "surfboard", "tennis racket", "bottle", "N/A", "wine glass", "cup", "fork", "knife", "spoon", "bowl", "banana", "apple", "sandwich", "orange", "broccoli", "carrot", "hot dog", "pizza", "donut", "cake", "chair", "couch", "potted plant", "bed", "N/A", "dining table", "N/A", "N/A", "toilet", "N/A", "tv", "laptop", "mouse", "remote", "keyboard", "cell phone", "microwave", "oven", "toaster", "sink", "refrigerator", "N/A", "book", "clock", "vase", "scissors", "teddy bear", "hair drier", "toothbrush"]
      score_threshold: 0.6
      eval_split: test
      eval_batch_size: 2
      model:
        backbone: resnet50
        norm: frozen_batch
        trainable_layers: 3
        fpn_channels: 256
        representation_size: 1024
        mask_head_layers: 4
        mask_head_channels: 256
        min_size: 800
        max_size: 1333
        anchor_sizes: [32, 64, 128, 256, 512]
        aspect_ratios: [0.5, 1.0, 2.0]
        rpn_post_nms_top_n_train: 2000
        box_batch_size_per_image: 512
        rpn_pre_nms_top_n_test: 1000
        rpn_post_nms_top_n_test: 1000
        box_detections_per_img: 100
        box_score_thresh: 0.05
        pretrained_weights: data/06_models/pretrained/maskrcnn_resnet50_fpn_coco.pth
      train:
        epochs: 0               # 0: the checkpoint is used as it is, no training
        steps_per_epoch: 1
        batch_size: 2
        optimizer: sgd
        lr: 0.0
        warmup_steps: 0
        crop: null
        seed: 0
