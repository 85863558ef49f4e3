# Pose regression (the masking study) and localization at night.
pose_frames:
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/05_model_input/localization/pose_frames.parquet
  metadata: {kedro-viz: {layer: 05_model_input}}

pose_models_ut:
  type: partitions.PartitionedDataset
  path: ${globals:data_root}/06_models/localization/UT
  dataset: night_pipeline.datasets.torch_model_dataset.TorchModelDataset
  filename_suffix: .pt
  metadata: {kedro-viz: {layer: 06_models}}

pose_models_mt:
  type: partitions.PartitionedDataset
  path: ${globals:data_root}/06_models/localization/MT
  dataset: night_pipeline.datasets.torch_model_dataset.TorchModelDataset
  filename_suffix: .pt
  metadata: {kedro-viz: {layer: 06_models}}

pose_predictions:
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/07_model_output/localization/pose_predictions.parquet
  metadata: {kedro-viz: {layer: 07_model_output}}

pose_baseline_predictions:
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/07_model_output/localization/pose_baseline_predictions.parquet
  metadata: {kedro-viz: {layer: 07_model_output}}

pose_errors:
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/08_reporting/localization/pose_errors.parquet
  metadata: {kedro-viz: {layer: 08_reporting}}

pose_table:
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: pandas.CSVDataset
    filepath: ${globals:data_root}/08_reporting/pose_table.csv
    save_args: {index: false, float_format: "%.4f"}
  metadata: {kedro-viz: {layer: 08_reporting}}

pose_errors_by_masked_fraction:
  type: pandas.CSVDataset
  filepath: ${globals:data_root}/08_reporting/localization/pose_errors_by_masked_fraction.csv
  save_args: {index: false, float_format: "%.4f"}
  metadata: {kedro-viz: {layer: 08_reporting}}

pose_error_figures@plot:
  type: matplotlib.MatplotlibDataset
  filepath: ${globals:data_root}/08_reporting/localization/figures
  save_args: {dpi: 110}
  overwrite: true
  metadata: {kedro-viz: {layer: 08_reporting}}

saliency_figures@plot:
  type: matplotlib.MatplotlibDataset
  filepath: ${globals:data_root}/08_reporting/localization/saliency
  save_args: {dpi: 110}
  overwrite: true
  metadata: {kedro-viz: {layer: 08_reporting}}

saliency_report:
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: json.JSONDataset
    filepath: ${globals:data_root}/08_reporting/localization/saliency_report.json
    save_args: {indent: 1}
  metadata: {kedro-viz: {layer: 08_reporting}}

# written by the night_localization pipeline once converted_frames (translation) exists
night_localization:   # every protocol's rows, with a protocol column
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: pandas.CSVDataset
    filepath: ${globals:data_root}/08_reporting/night_localization.csv
    save_args: {index: false, float_format: "%.4f"}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.night_localization":
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: pandas.CSVDataset
    filepath: ${globals:data_root}/08_reporting/{protocol}/night_localization.csv
    save_args: {index: false, float_format: "%.4f"}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.night_localization_errors":
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/08_reporting/{protocol}/localization/night_localization_errors.parquet
  metadata: {kedro-viz: {layer: 08_reporting}}

pose_error_figures@png:                 # the same files, read back as images by the report
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: partitions.PartitionedDataset
    path: ${globals:data_root}/08_reporting/localization/figures
    dataset: night_pipeline.datasets.image_dataset.OpenCVImageDataset
    filename_suffix: .png
  metadata: {kedro-viz: {layer: 08_reporting}}

saliency_figures@png:                 # the same files, read back as images by the report
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: partitions.PartitionedDataset
    path: ${globals:data_root}/08_reporting/localization/saliency
    dataset: night_pipeline.datasets.image_dataset.OpenCVImageDataset
    filename_suffix: .png
  metadata: {kedro-viz: {layer: 08_reporting}}
