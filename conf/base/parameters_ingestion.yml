# Ingestion: frames of every traversal decoded, measured and validated into the frame index.
ingestion:
  format: raw_layout             # raw_layout (traversals.csv + metadata.csv) | cambridge
  raw_root: ${globals:raw_root}  # the raw layout's root (frames' paths are relative to it)
  cambridge_root: ${globals:data_root}/01_raw/KingsCollege  # a Cambridge Landmarks scene (format: cambridge)
  workers: 2                     # decoding processes
  chunksize: 8                   # frames per task sent to a worker (memory ~ workers * chunksize frames)
  max_bad_fraction: 0.2          # the run fails when more frames than this are quarantined
  night_luminance_threshold: 0.25  # traversals without a condition: night below this median luminance
