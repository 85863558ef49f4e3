annotation:
  split:
    fractions: {train: 0.5, val: 0.15, test: 0.35}
    place_length_m: 20.0         # the test route is 60 m: few place boundaries for a sign to straddle
    block_frames: 5
