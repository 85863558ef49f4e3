"""RoI Align over torch's threads: bit-identical to torchvision's pooler, and so is a training run."""

from collections import OrderedDict

import pytest
import torch
from torchvision.ops import MultiScaleRoIAlign

from night_pipeline.segmentation.data import FrameDataset, Sampling
from night_pipeline.segmentation.model import build_maskrcnn
from night_pipeline.segmentation.roi_pooling import ThreadedMultiScaleRoIAlign
from night_pipeline.segmentation.train import TrainConfig, train_detector
from night_pipeline.training import RunOptions

LEVELS = ["0", "1", "2", "3"]


@pytest.fixture
def two_threads():
    before = torch.get_num_threads()
    torch.set_num_threads(2)  # the channels are split only with more than one thread
    yield
    torch.set_num_threads(before)


def _features(channels: int = 12) -> OrderedDict:
    gen = torch.Generator().manual_seed(0)
    return OrderedDict(
        (name, torch.randn(2, channels, 64 >> i, 64 >> i, generator=gen).requires_grad_())
        for i, name in enumerate(LEVELS)
    )


def _boxes() -> list[torch.Tensor]:
    # small boxes go to the finest level, large ones to coarser ones; the second image has no
    # large box, so one level pools nothing for it
    small = torch.tensor([[3.0, 4.0, 20.0, 18.0], [100.0, 80.0, 130.0, 120.0], [0.0, 0.0, 9.0, 9.0]])
    large = torch.tensor([[10.0, 10.0, 250.0, 240.0], [40.0, 0.0, 200.0, 150.0]])
    return [torch.cat([small, large]), small + 5.0]


@pytest.mark.parametrize("output_size", [7, 14])
def test_outputs_and_gradients_equal_torchvision_bit_for_bit(two_threads, output_size):
    features, boxes, shapes = _features(), _boxes(), [(256, 256), (256, 256)]
    reference = MultiScaleRoIAlign(LEVELS, output_size, 2)
    threaded = ThreadedMultiScaleRoIAlign(LEVELS, output_size, 2)
    expected, got = reference(features, boxes, shapes), threaded(features, boxes, shapes)
    assert got.shape == (8, 12, output_size, output_size)
    assert torch.equal(got, expected)
    assert expected.abs().sum() > 0
    upstream = torch.randn(expected.shape, generator=torch.Generator().manual_seed(1))
    want = torch.autograd.grad(expected, list(features.values()), upstream)
    have = torch.autograd.grad(got, list(features.values()), upstream)
    for level, (w, h) in enumerate(zip(want, have, strict=True)):
        assert torch.equal(h, w), f"gradient of level {level}"
    assert sum(float(w.abs().sum() > 0) for w in want) >= 2  # more than one level was pooled


def test_one_level_pooler_matches_torchvision(two_threads):
    features = OrderedDict([("0", _features()["0"])])
    boxes, shapes = _boxes(), [(64, 64), (64, 64)]
    expected = MultiScaleRoIAlign(["0"], 5, 2)(features, boxes, shapes)
    assert torch.equal(ThreadedMultiScaleRoIAlign(["0"], 5, 2)(features, boxes, shapes), expected)


def test_built_detector_trains_exactly_as_with_torchvision_poolers(two_threads, tiny_frames, tiny_model):
    config = TrainConfig(epochs=1, steps_per_epoch=2, batch_size=2, lr=1e-3, warmup_steps=1, seed=0)
    models = []
    for threaded in (True, False):
        torch.manual_seed(0)
        model = build_maskrcnn(["square", "disc"], **tiny_model)
        heads = model.roi_heads
        assert isinstance(heads.box_roi_pool, ThreadedMultiScaleRoIAlign)
        assert isinstance(heads.mask_roi_pool, ThreadedMultiScaleRoIAlign)
        if not threaded:  # torchvision's own poolers, as MaskRCNN builds them
            heads.box_roi_pool = MultiScaleRoIAlign(LEVELS, 7, 2)
            heads.mask_roi_pool = MultiScaleRoIAlign(LEVELS, 14, 2)
        trained, history = train_detector(
            model, FrameDataset(tiny_frames, Sampling(hflip=0.5)), config, RunOptions(progress=False)
        )
        models.append((trained.state_dict(), history))
    (threaded_state, threaded_history), (reference_state, reference_history) = models
    assert threaded_history == reference_history
    for key, value in reference_state.items():
        assert torch.equal(threaded_state[key], value), key
