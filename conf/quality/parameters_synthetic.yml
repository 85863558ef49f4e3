# Quality profile: a longer route and a second night traversal, so that patch training
# (>= 1,000 pairs), held-out test signs and pose regression have enough data on CPU.
synthetic:
  world:
    route_length_m: 600.0
  traversals:
    - {name: day_1, condition: day, start_offset_m: 0.0, speed_mps: 10.0, frame_interval_s: 0.1,
       lateral_offset_m: 0.0, start_time: "2019-03-25T14:02:00"}
    - {name: day_2, condition: day, start_offset_m: 0.43, speed_mps: 9.2, frame_interval_s: 0.11,
       lateral_offset_m: 0.3, start_time: "2019-03-25T16:40:00"}
    - {name: night_1, condition: night, start_offset_m: 0.71, speed_mps: 10.7, frame_interval_s: 0.095,
       lateral_offset_m: -0.25, start_time: "2019-03-25T21:15:00"}
    - {name: night_2, condition: night, start_offset_m: 0.2, speed_mps: 9.6, frame_interval_s: 0.105,
       lateral_offset_m: 0.15, start_time: "2019-03-26T22:05:00"}
