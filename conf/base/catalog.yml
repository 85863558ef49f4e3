# Raw layer: the dataset in the raw layout (the contract ingestion reads; see the README).
# The synthetic pipeline writes these; with your own data they are inputs.
raw_traversals:
  type: pandas.CSVDataset
  filepath: ${globals:raw_root}/traversals.csv
  save_args: {index: false}
  metadata: {kedro-viz: {layer: 01_raw}}

raw_metadata:
  type: partitions.PartitionedDataset
  path: ${globals:raw_root}
  dataset: {type: pandas.CSVDataset, save_args: {index: false}}
  filename_suffix: /metadata.csv
  metadata: {kedro-viz: {layer: 01_raw}}

raw_frames:   # every image file under raw_root: fingerprinted by the runner, so a changed frame re-runs ingestion
  type: night_pipeline.datasets.frame_folder_dataset.FrameFolderDataset
  path: ${globals:raw_root}
  metadata: {kedro-viz: {layer: 01_raw}}

raw_annotations:                # optional: a user's drive may have no labels at all
  type: night_pipeline.datasets.optional_dataset.OptionalDataset
  default: {}
  dataset:
    type: partitions.PartitionedDataset
    path: ${globals:raw_root}
    dataset: {type: json.JSONDataset}
    filename_suffix: /instances_coco.json
  metadata: {kedro-viz: {layer: 01_raw}}

raw_cameras:
  type: json.JSONDataset
  filepath: ${globals:raw_root}/cameras.json
  metadata: {kedro-viz: {layer: 01_raw}}

nearest_day_truth:   # optional: your own data has no synthetic truth (pairing then reports without it)
  type: night_pipeline.datasets.optional_dataset.OptionalDataset
  dataset:
    type: pandas.CSVDataset
    filepath: ${globals:raw_root}/truth/nearest_day.csv
    save_args: {index: false}
  metadata: {kedro-viz: {layer: 01_raw}}

synthetic_manifest:
  type: json.JSONDataset
  filepath: ${globals:raw_root}/synthetic_manifest.json
  metadata: {kedro-viz: {layer: 01_raw}}

synthetic_world:
  type: MemoryDataset
  copy_mode: assign

synthetic_plan:
  type: MemoryDataset
  copy_mode: assign

# not a node's input or output: where the incremental runner keeps the fingerprints of what it ran
# (it reads this entry's path from the catalog; without the entry, data/.incremental/)
incremental_manifest:
  type: json.JSONDataset
  filepath: ${globals:data_root}/.incremental/manifest.json
