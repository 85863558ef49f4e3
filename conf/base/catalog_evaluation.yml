"{protocol}.patch_scores":
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/08_reporting/{protocol}/patch_scores.parquet
  metadata: {kedro-viz: {layer: 08_reporting}}

matching_table:   # every protocol's rows, with a protocol column
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: pandas.CSVDataset
    filepath: ${globals:data_root}/08_reporting/matching_table.csv
    save_args: {index: false}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.matching_table":
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: pandas.CSVDataset
    filepath: ${globals:data_root}/08_reporting/{protocol}/matching_table.csv
    save_args: {index: false}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.matching_table_md":
  type: text.TextDataset
  filepath: ${globals:data_root}/08_reporting/{protocol}/matching_table.md
  metadata: {kedro-viz: {layer: 08_reporting}}

matching_verdict:   # every protocol's verdict, by protocol
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: json.JSONDataset
    filepath: ${globals:data_root}/08_reporting/matching_verdict.json
    save_args: {indent: 1}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.matching_verdict":
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: json.JSONDataset
    filepath: ${globals:data_root}/08_reporting/{protocol}/matching_verdict.json
    save_args: {indent: 1}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.frame_scores":
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/08_reporting/{protocol}/frame_scores.parquet
  metadata: {kedro-viz: {layer: 08_reporting}}

frame_matching_table:   # every protocol's rows, with a protocol column
  type: night_pipeline.datasets.optional_dataset.OptionalDataset
  dataset:
    type: pandas.CSVDataset
    filepath: ${globals:data_root}/08_reporting/frame_matching_table.csv
    save_args: {index: false}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.frame_matching_table":   # absent when no frame pair could be scored
  type: night_pipeline.datasets.optional_dataset.OptionalDataset
  dataset:
    type: pandas.CSVDataset
    filepath: ${globals:data_root}/08_reporting/{protocol}/frame_matching_table.csv
    save_args: {index: false}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.patch_grid_figure@plot":
  type: matplotlib.MatplotlibDataset
  filepath: ${globals:data_root}/08_reporting/{protocol}/patch_grid.png
  save_args: {dpi: 110}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.patch_grid_figure@png":
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: night_pipeline.datasets.image_dataset.OpenCVImageDataset
    filepath: ${globals:data_root}/08_reporting/{protocol}/patch_grid.png
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.verified_counts_figure@plot":
  type: matplotlib.MatplotlibDataset
  filepath: ${globals:data_root}/08_reporting/{protocol}/verified_counts.png
  save_args: {dpi: 110}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.verified_counts_figure@png":
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: night_pipeline.datasets.image_dataset.OpenCVImageDataset
    filepath: ${globals:data_root}/08_reporting/{protocol}/verified_counts.png
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.example_matches_figure@plot":
  type: matplotlib.MatplotlibDataset
  filepath: ${globals:data_root}/08_reporting/{protocol}/example_matches.png
  save_args: {dpi: 110}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.example_matches_figure@png":
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: night_pipeline.datasets.image_dataset.OpenCVImageDataset
    filepath: ${globals:data_root}/08_reporting/{protocol}/example_matches.png
  metadata: {kedro-viz: {layer: 08_reporting}}
# the second day target (control_day): the same test patches against another day drive
"{protocol}.control_patch_scores":
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/08_reporting/{protocol}/control_patch_scores.parquet
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.control_matching_table":   # absent when control_day is left out
  type: night_pipeline.datasets.optional_dataset.OptionalDataset
  dataset:
    type: pandas.CSVDataset
    filepath: ${globals:data_root}/08_reporting/{protocol}/control_matching_table.csv
    save_args: {index: false}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.control_matching_table_md":
  type: text.TextDataset
  filepath: ${globals:data_root}/08_reporting/{protocol}/control_matching_table.md
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.control_matching_verdict":   # absent when control_day is left out
  type: night_pipeline.datasets.optional_dataset.OptionalDataset
  dataset:
    type: json.JSONDataset
    filepath: ${globals:data_root}/08_reporting/{protocol}/control_matching_verdict.json
    save_args: {indent: 1}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.matching_table_by_target":   # both day targets, a `target` column
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: pandas.CSVDataset
    filepath: ${globals:data_root}/08_reporting/{protocol}/matching_table_by_target.csv
    save_args: {index: false}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.matching_verdict_by_target":
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: json.JSONDataset
    filepath: ${globals:data_root}/08_reporting/{protocol}/matching_verdict_by_target.json
    save_args: {indent: 1}
  metadata: {kedro-viz: {layer: 08_reporting}}
