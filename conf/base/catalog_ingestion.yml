# Ingestion outputs (the frame index is the contract later stages read).
ingestion_listing:
  type: MemoryDataset
  copy_mode: assign

ingestion_inspection:
  type: MemoryDataset
  copy_mode: assign

frame_index:
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/02_intermediate/frame_index.parquet
  metadata: {kedro-viz: {layer: 02_intermediate}}

ingestion_report:
  type: json.JSONDataset
  filepath: ${globals:data_root}/08_reporting/ingestion_report.json
  save_args: {indent: 1}
  metadata: {kedro-viz: {layer: 08_reporting}}
