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
  # Harder benchmarks (spec.apply_named_set), chosen before any table of them was seen: the
  # query drives (the day control day_2 and both nights) a lane (3.0 m of the 3.5 m lanes) or half
  # a lane aside from the map's day_1 with headings 4-6 degrees off the road (a lane change, well
  # inside the 60 degree field of view), as Aachen's and RobotCar's queries differ from their maps
  # in viewpoint; and a harsher night: half the ambient light and the lamps' power, 0.7 of the
  # exposure, twice the read and shot noise, a 4 px motion smear (10 m/s, a 1/30 s exposure, a
  # little yaw) and veiling glare around every light. `hard` is both.
  named_sets:
    viewpoint:
      traversals: &viewpoint
        - {name: day_1, condition: day, start_offset_m: 0.0, speed_mps: 10.0, frame_interval_s: 0.1,
           lateral_offset_m: 0.0, start_time: "2019-03-25T14:02:00"}
        - {name: day_2, condition: day, start_offset_m: 0.43, speed_mps: 9.2, frame_interval_s: 0.11,
           lateral_offset_m: 3.0, heading_offset_deg: -4.0, start_time: "2019-03-25T16:40:00"}
        - {name: night_1, condition: night, start_offset_m: 0.71, speed_mps: 10.7, frame_interval_s: 0.095,
           lateral_offset_m: 3.0, heading_offset_deg: 5.0, start_time: "2019-03-25T21:15:00"}
        - {name: night_2, condition: night, start_offset_m: 0.2, speed_mps: 9.6, frame_interval_s: 0.105,
           lateral_offset_m: 1.5, heading_offset_deg: -6.0, start_time: "2019-03-26T22:05:00"}
    harsh_night:
      lighting: &harsh_night
        night_ambient: 0.0125
        lamp_power: 15.0
        night_exposure: 0.7
        read_noise: 0.024
        shot_noise: 0.03
        night_motion_blur_px: 4.0
        glare_gain: 0.35
        glare_sigma_px: 60.0
    hard:
      traversals: *viewpoint
      lighting: *harsh_night
