synthetic:
  # conf/quality's `hard` set (chosen there before any table of it was seen) on conf/base's three
  # traversals: the day control and the night drive a lane (3.0 m) aside from the map's day_1 with
  # headings 4 and 5 degrees off the road, and the harsher night (half the ambient light and the
  # lamps' power, 0.7 of the exposure, twice the noise, a 4 px motion smear, veiling glare).
  # Measured at 7e5efb4 (docs/results/base_hard_7e5efb4/): the day control localizes 1.00, no night
  # input more than 0.03; pairing's ORB verification finds 5 of 301 night frames' day frames.
  named_set: hard
  named_sets:
    hard:
      traversals:
        - {name: day_1, condition: day, start_offset_m: 0.0, speed_mps: 10.0, frame_interval_s: 0.1,
           lateral_offset_m: 0.0, start_time: "2019-03-25T14:02:00"}
        - {name: day_2, condition: day, start_offset_m: 0.43, speed_mps: 9.2, frame_interval_s: 0.11,
           lateral_offset_m: 3.0, heading_offset_deg: -4.0, start_time: "2019-03-25T16:40:00"}
        - {name: night_1, condition: night, start_offset_m: 0.71, speed_mps: 10.7, frame_interval_s: 0.095,
           lateral_offset_m: 3.0, heading_offset_deg: 5.0, start_time: "2019-03-25T21:15:00"}
      lighting:
        night_ambient: 0.0125
        lamp_power: 15.0
        night_exposure: 0.7
        read_noise: 0.024
        shot_noise: 0.03
        night_motion_blur_px: 4.0
        glare_gain: 0.35
        glare_sigma_px: 60.0
