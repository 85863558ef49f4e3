synthetic:
  # conf/quality's `viewpoint` set (chosen there before any table of it was seen) on conf/base's
  # three traversals: the day control and the night drive a lane (3.0 m) aside from the map's day_1
  # with headings 4 and 5 degrees off the road; the night is conf/base's. Beside conf/base_hard
  # (this and the harsher night), it says which of the two makes the night fail there.
  named_set: viewpoint
  named_sets:
    viewpoint:
      traversals:
        - {name: day_1, condition: day, start_offset_m: 0.0, speed_mps: 10.0, frame_interval_s: 0.1,
           lateral_offset_m: 0.0, start_time: "2019-03-25T14:02:00"}
        - {name: day_2, condition: day, start_offset_m: 0.43, speed_mps: 9.2, frame_interval_s: 0.11,
           lateral_offset_m: 3.0, heading_offset_deg: -4.0, start_time: "2019-03-25T16:40:00"}
        - {name: night_1, condition: night, start_offset_m: 0.71, speed_mps: 10.7, frame_interval_s: 0.095,
           lateral_offset_m: 3.0, heading_offset_deg: 5.0, start_time: "2019-03-25T21:15:00"}
