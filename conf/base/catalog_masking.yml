dynamic_masks:
  type: partitions.PartitionedDataset
  path: ${globals:data_root}/04_feature/dynamic_masks
  dataset: night_pipeline.datasets.image_dataset.OpenCVImageDataset
  filename_suffix: .png
  overwrite: true              # a rerun leaves no mask of a frame that is gone
  metadata: {kedro-viz: {layer: 04_feature}}

mask_stats:
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/04_feature/mask_stats.parquet
  metadata: {kedro-viz: {layer: 04_feature}}

channel_statistics:
  type: json.JSONDataset
  filepath: ${globals:data_root}/04_feature/channel_statistics.json
  metadata: {kedro-viz: {layer: 04_feature}}

masking_metrics:
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: json.JSONDataset
    filepath: ${globals:data_root}/08_reporting/masking_metrics.json
    save_args: {indent: 1}
  metadata: {kedro-viz: {layer: 08_reporting}}
