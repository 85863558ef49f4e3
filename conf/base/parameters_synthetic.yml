# The synthetic drive: a 3-D street driven in several traversals, rendered day and night,
# with instance masks, poses and GPS. Same parameters and seed give byte-identical files.
synthetic:
  seed: 2019
  raw_root: ${globals:raw_root}
  workers: 2                     # rendering processes; the result does not depend on it
  image:
    width: 640
    height: 512
    hfov_deg: 60.0
    channels: 1                  # 1: 8-bit grayscale like the thesis camera; 3: RGB
    format: png                  # png | bmp | tif | jpg
  camera:
    name: cam0
    height_m: 1.4
    pitch_deg: -2.0
  world:
    route_length_m: 300.0
    max_turn_deg: 25.0
    lane_width_m: 3.5
    parking_width_m: 2.0
    sidewalk_width_m: 2.5
    texture_px_per_m: 40.0
    building_length_m: [8.0, 20.0]
    building_height_m: [6.0, 15.0]
    lit_window_share: 0.3        # windows lit at night
    sign_designs: [speed_limit, warning, stop, info, priority, no_entry]
    sign_spacing_m: [7.0, 12.0]   # dense enough for >= 10 held-out test signs
    sign_size_m: [0.6, 0.9]
    left_sign_share: 0.25
    lamp_spacing_m: 30.0
    tree_spacing_m: 25.0         # null: no trees
  gps:
    origin_lat: 44.3114          # Brookings, SD, where the thesis drove
    origin_lon: -96.7984
    origin_alt: 500.0
    noise_m: 3.0                 # stationary sigma per axis
    noise_correlation: 0.9       # AR(1) from frame to frame, as a receiver's error drifts
    heading_noise_deg: 3.0
  traversals:                    # frame spacing about 1 m; offsets and timing differ
    - {name: day_1, condition: day, start_offset_m: 0.0, speed_mps: 10.0, frame_interval_s: 0.1,
       lateral_offset_m: 0.0, start_time: "2019-03-25T14:02:00"}
    - {name: day_2, condition: day, start_offset_m: 0.43, speed_mps: 9.2, frame_interval_s: 0.11,
       lateral_offset_m: 0.3, start_time: "2019-03-25T16:40:00"}
    - {name: night_1, condition: night, start_offset_m: 0.71, speed_mps: 10.7, frame_interval_s: 0.095,
       lateral_offset_m: -0.25, start_time: "2019-03-25T21:15:00"}
  dynamic_objects:               # objects per 100 m, placed independently per traversal
    parked_cars: 3.0
    oncoming_cars: 1.5
    pedestrians: 4.0
    bicycles: 1.0
  annotation:
    classes: [traffic_sign, street_lamp, car, person, bicycle]
    min_area_px: 16              # smaller visible parts are not annotated
  lighting: {}                   # overrides of night_pipeline.synthetic.render.Lighting
  # Harder benchmarks as named blocks of overrides of the keys above (conf/quality: viewpoint,
  # harsh_night, hard); `--params synthetic.named_set=<name>` renders one (in its own data_root:
  # it replaces the drive in raw_root). Traversals may drive lateral_offset_m (|.| <= lane width)
  # aside and look heading_offset_deg (|.| <= 30) off the road.
  named_set: null
  named_sets: null
