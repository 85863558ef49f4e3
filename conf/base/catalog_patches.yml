semantic_objects:
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/04_feature/semantic_objects.parquet
  metadata: {kedro-viz: {layer: 04_feature}}

patch_pairs:
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  default: {}
  dataset:
    type: partitions.PartitionedDataset
    path: ${globals:data_root}/05_model_input/patch_pairs
    dataset: night_pipeline.datasets.image_dataset.OpenCVImageDataset
    filename_suffix: .png
    overwrite: true
  metadata: {kedro-viz: {layer: 05_model_input}}

patches:
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: pandas.ParquetDataset
    filepath: ${globals:data_root}/05_model_input/patches.parquet
  metadata: {kedro-viz: {layer: 05_model_input}}

street_lamps:
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/04_feature/street_lamps.parquet
  metadata: {kedro-viz: {layer: 04_feature}}

patches_report:
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: json.JSONDataset
    filepath: ${globals:data_root}/08_reporting/patches_report.json
    save_args: {indent: 1}
  metadata: {kedro-viz: {layer: 08_reporting}}
