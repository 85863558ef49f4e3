# Segmentation artefacts. One entry per model through dataset factories: "<model>.segmentation_model"
# for any namespace the pipeline is instantiated under (conf/base: detector; conf/paper: semantic, dynamic),
# and that model's metrics and instances.
"{model}.segmentation_model":
  type: night_pipeline.datasets.torch_model_dataset.TorchModelDataset
  filepath: ${globals:data_root}/06_models/segmentation/{model}/model.pt
  metadata: {kedro-viz: {layer: 06_models}}

"segmentation_metrics_{model}":
  type: json.JSONDataset
  filepath: ${globals:data_root}/08_reporting/segmentation/{model}_metrics.json
  save_args: {indent: 1}
  metadata: {kedro-viz: {layer: 08_reporting}}

"segmentation_instances_{model}":
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/07_model_output/segmentation/{model}_instances.parquet
  metadata: {kedro-viz: {layer: 07_model_output}}

instances:
  type: pandas.ParquetDataset
  filepath: ${globals:data_root}/07_model_output/instances.parquet
  metadata: {kedro-viz: {layer: 07_model_output}}

segmentation_metrics:
  type: night_pipeline.datasets.optional_dataset.OptionalDataset   # absent when its stage is left out
  dataset:
    type: json.JSONDataset
    filepath: ${globals:data_root}/08_reporting/segmentation_metrics.json
    save_args: {indent: 1}
  metadata: {kedro-viz: {layer: 08_reporting}}
