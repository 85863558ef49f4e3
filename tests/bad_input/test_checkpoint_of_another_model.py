"""A real checkpoint of another model: the pose regressor's backbone weights of another
backbone, and a state_dict whose tensors do not fit a saved translator's generator. Each error
names the file and the parameter (torch's size-mismatch error named neither)."""

import numpy as np
import pytest
import torch
import torchvision

from night_pipeline.checkpoints import CheckpointError
from night_pipeline.localization.regressor import build_pose_regressor
from night_pipeline.translation import GlobalPix2Pix, load_translator


def test_resnet34_weights_for_a_resnet18_backbone(tmp_path):
    path = tmp_path / "resnet34.pth"
    torch.save(torchvision.models.resnet34(weights=None).state_dict(), path)
    with pytest.raises(
        CheckpointError,
        match=rf"^localization.regressor.checkpoints.resnet18: checkpoint "
        rf"'{path}' does not fit the (ResNet|resnet18 backbone)",
    ):
        build_pose_regressor("resnet18", checkpoint=str(path))


def test_a_generator_of_another_size_in_a_saved_translator(tmp_path):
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
    weights = tmp_path / "global_pix2pix" / "generator.pt"
    torch.save({k: torch.zeros(1) for k in torch.load(weights, weights_only=True)}, weights)
    with pytest.raises(
        CheckpointError,
        match=r"^the global_pix2pix translator saved under .*: checkpoint "
        r"'.*generator.pt' does not fit the UnetGenerator: .*size mismatch",
    ):
        load_translator(tmp_path / "global_pix2pix", device="cpu")
