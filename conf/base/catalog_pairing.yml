# Pairing outputs.
frame_pairs:
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/03_primary/frame_pairs.parquet
  metadata: {kedro-viz: {layer: 03_primary}}

gps_baseline_pairs:
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/08_reporting/pairing_gps_baseline.parquet
  metadata: {kedro-viz: {layer: 08_reporting}}

pairing_metrics:
  type: json.JSONDataset
  filepath: ${globals:data_root}/08_reporting/pairing_metrics.json
  save_args: {indent: 1}
  metadata: {kedro-viz: {layer: 08_reporting}}

control_frame_pairs:   # night frames paired with pairing.control_traversal (absent when it is null)
  type: night_pipeline.datasets.optional_dataset.OptionalDataset
  dataset:
    type: pandas.ParquetDataset
    filepath: ${globals:data_root}/03_primary/control_frame_pairs.parquet
  metadata: {kedro-viz: {layer: 03_primary}}
