# Ingestion: frames of every traversal decoded, measured and validated into the frame index.
ingestion:
  format: raw_layout             # raw_layout (traversals.csv + metadata.csv) | cambridge
  raw_root: ${globals:raw_root}  # the raw layout's root (frames' paths are relative to it)
  cambridge_root: ${globals:data_root}/01_raw/KingsCollege  # a Cambridge Landmarks scene (format: cambridge)
  workers: 2                     # decoding processes (an integer >= 1, or auto: one per CPU)
  chunksize: 8                   # frames per task sent to a worker (memory ~ workers * chunksize frames)
  max_bad_fraction: 0.2          # the run fails when more frames than this are quarantined
  night_luminance_threshold: 0.25  # traversals without a condition: night below this median luminance
  max_pixels: 50000000           # a frame whose header declares more is quarantined before decoding
  min_side: 16                   # a frame with a shorter side is quarantined (ORB finds nothing in it); 16 is also the floor
  allow_outside_root: false      # true: metadata may name files outside raw_root (symlinks included)
