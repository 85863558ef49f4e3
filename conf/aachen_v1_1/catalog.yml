# Aachen Day-Night v1.1 profile: the raw layout's tables are read from the dataset's own layout
# (night_pipeline.formats.benchmark_layout), nothing converted or copied: traversal db (day, the
# reference model's poses and cameras), night and day (the query lists' intrinsics, no pose:
# the truth is the benchmark server's). There is no synthetic truth.
raw_traversals:
  type: night_pipeline.datasets.benchmark_dataset.BenchmarkDataset
  root: ${globals:raw_root}
  layout: aachen_v1_1
  part: traversals
  query_sets: [night, day]
raw_metadata:
  type: night_pipeline.datasets.benchmark_dataset.BenchmarkDataset
  root: ${globals:raw_root}
  layout: aachen_v1_1
  part: metadata
  query_sets: [night, day]
raw_cameras:
  type: night_pipeline.datasets.benchmark_dataset.BenchmarkDataset
  root: ${globals:raw_root}
  layout: aachen_v1_1
  part: cameras
  query_sets: [night, day]
