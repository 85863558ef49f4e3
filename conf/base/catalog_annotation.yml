# Annotation outputs: the canonical label set and the split every later pipeline reuses.
annotations:
  type: json.JSONDataset
  filepath: ${globals:data_root}/03_primary/annotations.json
  metadata: {kedro-viz: {layer: 03_primary}}

data_split:
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/03_primary/data_split.parquet
  metadata: {kedro-viz: {layer: 03_primary}}

transferred_annotations:
  type: json.JSONDataset
  filepath: ${globals:data_root}/03_primary/transferred_annotations.json
  metadata: {kedro-viz: {layer: 03_primary}}

annotation_report:
  type: json.JSONDataset
  filepath: ${globals:data_root}/08_reporting/annotation_report.json
  save_args: {indent: 1}
  metadata: {kedro-viz: {layer: 08_reporting}}

stage_plan:   # which label- and pose-dependent stages this drive can feed (night_pipeline.stages)
  type: json.JSONDataset
  filepath: ${globals:data_root}/08_reporting/stage_plan.json
  save_args: {indent: 1}
  metadata: {kedro-viz: {layer: 08_reporting}}
