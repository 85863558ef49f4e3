"""Instance segmentation: the Mask R-CNN builder, training, evaluation and inference (no Kedro here)."""
