"""Two-iteration training: checkpoints every epoch, resume reaches the same state, NaN stops."""

import torch

from night_pipeline.segmentation.data import FrameDataset, Sampling
from night_pipeline.segmentation.model import build_maskrcnn
from night_pipeline.segmentation.train import CHECKPOINT_NAME, TrainConfig, train_detector
from night_pipeline.training import RunOptions

CONFIG = TrainConfig(epochs=2, steps_per_epoch=1, batch_size=2, lr=1e-3, warmup_steps=1, seed=0, hflip=0.5)


def _fresh(tiny_model: dict):
    torch.manual_seed(0)
    return build_maskrcnn(["square", "disc"], **tiny_model)


def test_resume_after_kill_matches_uninterrupted_run(tiny_frames, tiny_model, tmp_path):
    full, history = train_detector(
        _fresh(tiny_model),
        FrameDataset(tiny_frames, Sampling(hflip=0.5)),
        CONFIG,
        RunOptions(checkpoint_dir=tmp_path / "a", progress=False),
    )
    assert len(history) == 2 and all(h["loss"] > 0 for h in history)
    assert (tmp_path / "a" / CHECKPOINT_NAME).exists()
    # a run killed after epoch 1 ...
    train_detector(
        _fresh(tiny_model),
        FrameDataset(tiny_frames, Sampling(hflip=0.5)),
        CONFIG,
        RunOptions(checkpoint_dir=tmp_path / "b", progress=False, stop_after_epochs=1),
    )
    state = torch.load(tmp_path / "b" / CHECKPOINT_NAME, weights_only=False)
    assert state["epoch"] == 0 and "optimizer" in state and "scheduler" in state and "rng" in state
    # ... continues from its checkpoint and ends in the same state
    resumed, history_b = train_detector(
        _fresh(tiny_model),
        FrameDataset(tiny_frames, Sampling(hflip=0.5)),
        CONFIG,
        RunOptions(checkpoint_dir=tmp_path / "b", progress=False),
    )
    assert [h["epoch"] for h in history_b] == [1, 2]
    for key, value in full.state_dict().items():
        assert torch.allclose(resumed.state_dict()[key], value, atol=1e-6), key
    assert abs(history_b[-1]["loss"] - history[-1]["loss"]) < 1e-5


def test_changed_configuration_does_not_resume(tiny_frames, tiny_model, tmp_path):
    train_detector(
        _fresh(tiny_model),
        FrameDataset(tiny_frames),
        CONFIG,
        RunOptions(checkpoint_dir=tmp_path, progress=False, stop_after_epochs=1),
    )
    other = TrainConfig(**{**CONFIG.__dict__, "lr": 5e-4})
    _, history = train_detector(
        _fresh(tiny_model),
        FrameDataset(tiny_frames),
        other,
        RunOptions(checkpoint_dir=tmp_path, progress=False, stop_after_epochs=1),
    )
    assert [h["epoch"] for h in history] == [1]


def test_nan_loss_stops_with_a_message_and_saves_nothing(tiny_frames, tiny_model, tmp_path):
    model = _fresh(tiny_model)
    with torch.no_grad():
        model.rpn.head.cls_logits.weight.fill_(float("nan"))
    try:
        train_detector(
            model, FrameDataset(tiny_frames), CONFIG, RunOptions(checkpoint_dir=tmp_path, progress=False)
        )
    except FloatingPointError as exc:
        assert "epoch 1 step 1" in str(exc) and "lower lr" in str(exc)
    else:
        raise AssertionError("a NaN loss must stop training")
    assert not (tmp_path / CHECKPOINT_NAME).exists()


def test_crops_keep_full_detail(tiny_frames):
    dataset = FrameDataset(tiny_frames, Sampling(crop=[32, 32], object_bias=1.0), seed=1)
    image, target = dataset[0]
    assert image.shape == (3, 32, 32)
    assert len(target["boxes"]) >= 1 and target["masks"].shape[1:] == (32, 32)
    boxes = target["boxes"]
    assert (boxes[:, 2] > boxes[:, 0]).all() and (boxes[:, 3] > boxes[:, 1]).all()
