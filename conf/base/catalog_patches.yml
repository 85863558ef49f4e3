"{protocol}.semantic_objects":
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/04_feature/{protocol}/semantic_objects.parquet
  metadata: {kedro-viz: {layer: 04_feature}}

"{protocol}.patch_pairs":
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  default: {}
  dataset:
    type: partitions.PartitionedDataset
    path: ${globals:data_root}/05_model_input/{protocol}/patch_pairs
    dataset: night_pipeline.datasets.image_dataset.OpenCVImageDataset
    filename_suffix: .png
    overwrite: true
  metadata: {kedro-viz: {layer: 05_model_input}}

"{protocol}.patches":
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: pandas.ParquetDataset
    filepath: ${globals:data_root}/05_model_input/{protocol}/patches.parquet
  metadata: {kedro-viz: {layer: 05_model_input}}

street_lamps:
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/04_feature/street_lamps.parquet
  metadata: {kedro-viz: {layer: 04_feature}}

"{protocol}.patches_report":
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: json.JSONDataset
    filepath: ${globals:data_root}/08_reporting/{protocol}/patches_report.json
    save_args: {indent: 1}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.protocol_split":   # data_split as the protocol assigns it (protocols.<name>)
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/03_primary/{protocol}/protocol_split.parquet
  metadata: {kedro-viz: {layer: 03_primary}}

"{protocol}.protocol_instances":   # the instances its test patches are cut around
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/04_feature/{protocol}/protocol_instances.parquet
  metadata: {kedro-viz: {layer: 04_feature}}

"{protocol}.control_patch_pairs":   # the test patches against the control day drive (control_day)
  type: night_pipeline.datasets.optional_dataset.OptionalDataset
  default: {}
  dataset:
    type: partitions.PartitionedDataset
    path: ${globals:data_root}/05_model_input/{protocol}/control_patch_pairs
    dataset: night_pipeline.datasets.image_dataset.OpenCVImageDataset
    filename_suffix: .png
    overwrite: true
  metadata: {kedro-viz: {layer: 05_model_input}}

"{protocol}.control_patches":
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when control_day is left out
  dataset:
    type: pandas.ParquetDataset
    filepath: ${globals:data_root}/05_model_input/{protocol}/control_patches.parquet
  metadata: {kedro-viz: {layer: 05_model_input}}
