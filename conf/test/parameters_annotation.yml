annotation:
  split:
    place_length_m: 8.0          # the test route is 40 m
    block_frames: 5
