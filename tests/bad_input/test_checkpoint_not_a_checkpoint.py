"""A text file where a checkpoint belongs, at every reader of a checkpoint: a segmentation
model's ``pretrained_weights`` (used to give torch's "Weights only load failed ... Unsupported
operand", naming neither file nor parameter), the pose regressor's ``checkpoints``, a saved
translator's weights and a training loop's resume checkpoint. Each error names the file, the
parameter (or the saved translator) and what the file looks like."""

import numpy as np
import pytest

from night_pipeline.checkpoints import CheckpointError, MissingCheckpoint
from night_pipeline.localization.regressor import build_pose_regressor
from night_pipeline.segmentation.steps import detector_training_setup, train_segmentation_model
from night_pipeline.training import load_checkpoint
from night_pipeline.translation import GlobalPix2Pix, load_translator

TEXT = "not a checkpoint\n"


def _text_file(tmp_path, name="weights.pth"):
    path = tmp_path / name
    path.write_text(TEXT)
    return path


def _detector(weights, **model):
    return {
        "name": "detector",
        "classes": ["car", "person"],
        "train": {},
        "model": {"backbone": "resnet18", "pretrained_weights": str(weights), **model},
    }


def test_segmentation_pretrained_weights_name_the_file_and_the_parameter(tmp_path):
    path = _text_file(tmp_path)
    with pytest.raises(CheckpointError) as err:
        detector_training_setup(None, {}, _detector(path))
    assert str(err.value).startswith(
        f"segmentation.models.detector.model.pretrained_weights: checkpoint '{path}' is not a torch "
        "checkpoint: a text file of 17 bytes starting 'not a checkpoint'; torch said "
    )
    assert err.value.path == str(path)


def test_a_coco_checkpoint_names_the_file_and_the_parameter(tmp_path):
    path = _text_file(tmp_path)
    with pytest.raises(
        CheckpointError,
        match=r"^segmentation.models.detector.model.pretrained_weights: "
        rf"checkpoint '{path}' is not a torch checkpoint: a text file",
    ):
        train_segmentation_model(None, {}, _detector(path, pretrained_label_set="coco"))


def test_a_missing_pretrained_weights_file_is_named_too(tmp_path):
    with pytest.raises(
        MissingCheckpoint,
        match=r"^segmentation.models.detector.model.pretrained_weights: "
        r"checkpoint '.*nothing.pth' does not exist",
    ):
        detector_training_setup(None, {}, _detector(tmp_path / "nothing.pth"))
    assert issubclass(MissingCheckpoint, FileNotFoundError)


def test_the_pose_regressors_backbone_checkpoint_names_the_parameter(tmp_path):
    path = _text_file(tmp_path)
    with pytest.raises(
        CheckpointError,
        match=r"^localization.regressor.checkpoints.resnet18: "
        rf"checkpoint '{path}' is not a torch checkpoint: a text file",
    ):
        build_pose_regressor("resnet18", checkpoint=str(path))


def test_a_saved_translators_weights_name_the_translator_folder(tmp_path):
    night = np.random.default_rng(0).integers(0, 256, size=(2, 32, 32)).astype(np.uint8)
    tiny = {
        "frame_size": [32, 32],
        "ngf": 4,
        "ndf": 4,
        "n_epochs": 1,
        "n_epochs_decay": 0,
        "batch_size": 2,
        "num_threads": 1,
    }
    translator = GlobalPix2Pix(tiny, device="cpu", seed=0)
    translator.fit(night, night)
    translator.save(tmp_path / "global_pix2pix")
    (tmp_path / "global_pix2pix" / "generator.pt").write_text(TEXT)
    with pytest.raises(
        CheckpointError,
        match=r"^the global_pix2pix translator saved under .*global_pix2pix: "
        r"checkpoint '.*generator.pt' is not a torch checkpoint",
    ):
        load_translator(tmp_path / "global_pix2pix", device="cpu")


def test_a_resume_checkpoint_names_the_folders_parameter_and_the_way_out(tmp_path):
    path = _text_file(tmp_path, "last.pt")
    with pytest.raises(
        CheckpointError,
        match=r"^segmentation.checkpoint_dir: checkpoint .*last.pt' is not a "
        r"torch checkpoint: a text file.*delete it, or set resume: false",
    ):
        load_checkpoint(path, "fingerprint", parameter="segmentation.checkpoint_dir")


def test_a_catalog_model_file_that_is_text_names_the_file(tmp_path):
    from kedro.io.core import DatasetError

    from night_pipeline.datasets.torch_model_dataset import TorchModelDataset

    path = _text_file(tmp_path, "model.pt")
    with pytest.raises(DatasetError) as err:  # Kedro's wrapper, naming the dataset
        TorchModelDataset(filepath=str(path)).load()
    assert str(err.value).endswith(
        f"\nTorchModelDataset: checkpoint '{path}' is not a torch checkpoint: a text file of 17 bytes "
        "starting 'not a checkpoint'; torch said UnpicklingError: Unsupported operand 110"
    )
