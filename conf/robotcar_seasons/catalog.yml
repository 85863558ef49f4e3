# RobotCar Seasons v2 profile: the raw layout's tables are read from the dataset's own layout
# (night_pipeline.formats.benchmark_layout), nothing converted or copied: traversal db (overcast-reference, the
# NVM model's poses, the cameras' intrinsics files) and night (its query list, no pose:
# the truth is the benchmark server's). There is no synthetic truth.
raw_traversals:
  type: night_pipeline.datasets.benchmark_dataset.BenchmarkDataset
  root: ${globals:raw_root}
  layout: robotcar_seasons
  part: traversals
  query_sets: [night]
raw_metadata:
  type: night_pipeline.datasets.benchmark_dataset.BenchmarkDataset
  root: ${globals:raw_root}
  layout: robotcar_seasons
  part: metadata
  query_sets: [night]
raw_cameras:
  type: night_pipeline.datasets.benchmark_dataset.BenchmarkDataset
  root: ${globals:raw_root}
  layout: robotcar_seasons
  part: cameras
  query_sets: [night]
