# The 3-D day map (mapping) and the localization against it (map_localization).
sfm_maps:   # one map of the day traversal per mapping.features configuration (SfMMaps: name -> SfMMap)
  type: night_pipeline.datasets.sfm_maps_dataset.SfMMapsDataset
  path: ${globals:data_root}/06_models/day_maps
  metadata: {kedro-viz: {layer: 06_models}}

map_report:
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: json.JSONDataset
    filepath: ${globals:data_root}/08_reporting/map_report.json
    save_args: {indent: 1}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.map_localization_errors":
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/07_model_output/{protocol}/map_localization_errors.parquet
  metadata: {kedro-viz: {layer: 07_model_output}}

map_localization:   # every protocol's rows, with a protocol column
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: pandas.CSVDataset
    filepath: ${globals:data_root}/08_reporting/map_localization.csv
    save_args: {index: false, float_format: "%.4f"}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.map_localization":
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: pandas.CSVDataset
    filepath: ${globals:data_root}/08_reporting/{protocol}/map_localization.csv
    save_args: {index: false, float_format: "%.4f"}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.map_localization_figure@plot":
  type: matplotlib.MatplotlibDataset
  filepath: ${globals:data_root}/08_reporting/{protocol}/map_localization_cdf.png
  save_args: {dpi: 110}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.map_localization_figure@png":          # the same file, read back as an image by the report
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: night_pipeline.datasets.image_dataset.OpenCVImageDataset
    filepath: ${globals:data_root}/08_reporting/{protocol}/map_localization_cdf.png
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.map_localization_poses":   # submission files (world → camera): <features>/<input>/<retrieval>/poses[_with_fallback].txt
  type: partitions.PartitionedDataset
  path: ${globals:data_root}/08_reporting/{protocol}/poses
  dataset: text.TextDataset
  filename_suffix: .txt
  overwrite: true                      # a rerun leaves no file of an input that is gone
  metadata: {kedro-viz: {layer: 08_reporting}}
