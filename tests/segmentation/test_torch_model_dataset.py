"""TorchModelDataset: save, exists, load into a ready model with the same outputs."""

import pytest
import torch
from kedro.io.core import DatasetError

from night_pipeline.datasets.torch_model_dataset import TorchModelDataset
from night_pipeline.segmentation.model import build_maskrcnn


def test_round_trip(tmp_path, tiny_model):
    torch.manual_seed(0)
    model = build_maskrcnn(["a", "b"], **tiny_model).eval()
    model.night_pipeline_metadata = {"name": "detector", "history": [{"epoch": 1, "loss": 1.5}]}
    dataset = TorchModelDataset(filepath=str(tmp_path / "models" / "model.pt"))
    assert not dataset.exists()
    dataset.save(model)
    assert dataset.exists() and not list((tmp_path / "models").glob(".*tmp"))
    loaded = dataset.load()
    assert not loaded.training
    assert loaded.night_pipeline_metadata["name"] == "detector"
    image = [torch.rand(3, 64, 64)]
    with torch.no_grad():
        a, b = model(image)[0], loaded(image)[0]
    assert torch.equal(a["boxes"], b["boxes"]) and torch.equal(a["scores"], b["scores"])
    assert "filepath" in str(dataset._describe())


def test_refuses_models_without_config_and_foreign_files(tmp_path):
    dataset = TorchModelDataset(filepath=str(tmp_path / "m.pt"))
    with pytest.raises(DatasetError, match="night_pipeline_config"):
        dataset.save(torch.nn.Linear(2, 2))
    torch.save({"weights": torch.zeros(1)}, tmp_path / "m.pt")
    with pytest.raises(DatasetError, match="is not a"):
        dataset.load()
