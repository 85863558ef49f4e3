synthetic:
  workers: 1
  image: {width: 160, height: 128}
  world:
    route_length_m: 60.0
    texture_px_per_m: 16.0
    sign_spacing_m: [8.0, 12.0]
  traversals:
    - {name: day_1, condition: day, start_offset_m: 0.0, speed_mps: 20.0, frame_interval_s: 0.1,
       lateral_offset_m: 0.0, start_time: "2019-03-25T14:02:00"}
    - {name: day_2, condition: day, start_offset_m: 0.6, speed_mps: 19.0, frame_interval_s: 0.11,
       lateral_offset_m: 0.3, start_time: "2019-03-25T16:40:00"}
    - {name: night_1, condition: night, start_offset_m: 1.1, speed_mps: 21.0, frame_interval_s: 0.095,
       lateral_offset_m: -0.25, start_time: "2019-03-25T21:15:00"}
    # a second night drive, so the known-map protocol (fit on night_1, test on night_2) runs too
    - {name: night_2, condition: night, start_offset_m: 0.4, speed_mps: 19.2, frame_interval_s: 0.105,
       lateral_offset_m: 0.15, start_time: "2019-03-26T22:05:00"}
  annotation: {min_area_px: 4}
