patch_scores:
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/08_reporting/patch_scores.parquet
  metadata: {kedro-viz: {layer: 08_reporting}}

matching_table:
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: pandas.CSVDataset
    filepath: ${globals:data_root}/08_reporting/matching_table.csv
    save_args: {index: false}
  metadata: {kedro-viz: {layer: 08_reporting}}

matching_table_md:
  type: text.TextDataset
  filepath: ${globals:data_root}/08_reporting/matching_table.md
  metadata: {kedro-viz: {layer: 08_reporting}}

matching_verdict:
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: json.JSONDataset
    filepath: ${globals:data_root}/08_reporting/matching_verdict.json
    save_args: {indent: 1}
  metadata: {kedro-viz: {layer: 08_reporting}}

frame_scores:
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/08_reporting/frame_scores.parquet
  metadata: {kedro-viz: {layer: 08_reporting}}

frame_matching_table:   # absent when no frame pair could be scored
  type: night_pipeline.datasets.optional_dataset.OptionalDataset
  dataset:
    type: pandas.CSVDataset
    filepath: ${globals:data_root}/08_reporting/frame_matching_table.csv
    save_args: {index: false}
  metadata: {kedro-viz: {layer: 08_reporting}}

patch_grid_figure@plot:
  type: matplotlib.MatplotlibDataset
  filepath: ${globals:data_root}/08_reporting/patch_grid.png
  save_args: {dpi: 110}
  metadata: {kedro-viz: {layer: 08_reporting}}

patch_grid_figure@png:
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: night_pipeline.datasets.image_dataset.OpenCVImageDataset
    filepath: ${globals:data_root}/08_reporting/patch_grid.png
  metadata: {kedro-viz: {layer: 08_reporting}}

verified_counts_figure@plot:
  type: matplotlib.MatplotlibDataset
  filepath: ${globals:data_root}/08_reporting/verified_counts.png
  save_args: {dpi: 110}
  metadata: {kedro-viz: {layer: 08_reporting}}

verified_counts_figure@png:
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: night_pipeline.datasets.image_dataset.OpenCVImageDataset
    filepath: ${globals:data_root}/08_reporting/verified_counts.png
  metadata: {kedro-viz: {layer: 08_reporting}}

example_matches_figure@plot:
  type: matplotlib.MatplotlibDataset
  filepath: ${globals:data_root}/08_reporting/example_matches.png
  save_args: {dpi: 110}
  metadata: {kedro-viz: {layer: 08_reporting}}

example_matches_figure@png:
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: night_pipeline.datasets.image_dataset.OpenCVImageDataset
    filepath: ${globals:data_root}/08_reporting/example_matches.png
  metadata: {kedro-viz: {layer: 08_reporting}}