# Labels as labelling tools export them, mapped to canonical classes and linked to frame_index.
annotation:
  raw_root: ${globals:raw_root}
  seed: 0
  use_raw_annotations: true      # the per-traversal COCO files in raw_root (the synthetic drive's)
  sources: []                    # user files: [{format: coco|labelme|cvat, path: glob relative to raw_root}]
  min_area_px: 1                 # smaller masks are dropped and counted
  max_unmatched_fraction: 0.5    # share of a label file's images that may fit no frame (logged); more: an error
  class_map:
    classes: [traffic_sign, street_lamp, car, person, bicycle]
    aliases: {sign: traffic_sign, traffic-sign: traffic_sign, "traffic sign": traffic_sign,
              lamp: street_lamp, street-lamp: street_lamp, streetlight: street_lamp, "street light": street_lamp,
              pedestrian: person, bike: bicycle, vehicle: car}
    static: [traffic_sign, street_lamp]      # static semantic classes (the thesis's patches)
    dynamic: [car, person, bicycle]          # potentially moving (the masking study)
    ignore: []                               # names dropped on import (counted in the report)
  split:
    fractions: {train: 0.62, val: 0.05, test: 0.33}   # >= 10 held-out test signs on the 300 m drive
    method: auto                 # auto | pose | gps | blocks
    place_length_m: 25.0         # a place is this stretch of route; all its frames share a split
    block_frames: 25             # without poses or GPS: blocks of consecutive frames
  label_transfer:
    classes: null                # null: the static classes
    statuses: [verified]         # frame_pairs status values to use
    min_area_px: 4
    iou_threshold: 0.5
