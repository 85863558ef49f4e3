"{protocol}.translators":
  type: night_pipeline.datasets.translator_dataset.TranslatorsDataset
  path: ${globals:data_root}/06_models/translation/{protocol}/methods
  metadata: {kedro-viz: {layer: 06_models}}

"{protocol}.translation_losses":   # one table per learned method; none when every learned method was left out
  type: night_pipeline.datasets.optional_dataset.OptionalDataset
  default: {}
  dataset:
    type: partitions.PartitionedDataset
    path: ${globals:data_root}/08_reporting/{protocol}/translation_losses
    dataset: pandas.ParquetDataset
    filename_suffix: .parquet
    overwrite: true
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.converted_patches":   # none for a drive without labels (no patches to convert)
  type: night_pipeline.datasets.optional_dataset.OptionalDataset
  default: {}
  dataset:
    type: partitions.PartitionedDataset
    path: ${globals:data_root}/07_model_output/{protocol}/converted_patches
    dataset: night_pipeline.datasets.image_dataset.OpenCVImageDataset
    filename_suffix: .png
    overwrite: true
  metadata: {kedro-viz: {layer: 07_model_output}}

# <method>/<frame_id>: a frame method's every night frame map_localization queries (its stride), paired
# or not; the patch paste's the frames with a verified day pair only (its patches are cut through it)
"{protocol}.converted_frames":
  type: night_pipeline.datasets.optional_dataset.OptionalDataset
  default: {}
  dataset:
    type: partitions.PartitionedDataset
    path: ${globals:data_root}/07_model_output/{protocol}/converted_frames
    dataset: night_pipeline.datasets.image_dataset.OpenCVImageDataset
    filename_suffix: .png
    overwrite: true
  metadata: {kedro-viz: {layer: 07_model_output}}

"{protocol}.translation_loss_figure@plot":
  type: matplotlib.MatplotlibDataset
  filepath: ${globals:data_root}/08_reporting/{protocol}/translation_losses.png
  save_args: {dpi: 110}
  metadata: {kedro-viz: {layer: 08_reporting}}

"{protocol}.translation_loss_figure@png":
  type: night_pipeline.datasets.image_dataset.OpenCVImageDataset
  filepath: ${globals:data_root}/08_reporting/{protocol}/translation_losses.png
  metadata: {kedro-viz: {layer: 08_reporting}}