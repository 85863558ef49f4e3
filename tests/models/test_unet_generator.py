import pytest
import torch

from night_pipeline.models import UnetGenerator, check_unet_input_size, init_weights, unet_depth_for


@pytest.mark.parametrize(
    ("height", "width", "channels", "depth"),
    [(32, 32, 1, 5), (64, 64, 1, 6), (128, 128, 1, 7), (32, 64, 3, 5)],
)
def test_output_shape_and_range(height, width, channels, depth):
    assert unet_depth_for(height, width) == depth
    torch.manual_seed(0)
    g = init_weights(UnetGenerator(channels, channels, depth, ngf=4))
    x = torch.rand(2, channels, height, width) * 2 - 1
    y = g(x)
    assert y.shape == (2, channels, height, width)
    assert y.min() >= -1 and y.max() <= 1


def test_depth_follows_size_like_the_reference():
    assert unet_depth_for(128, 128) == 7
    assert unet_depth_for(256, 256) == 8
    assert unet_depth_for(512, 640) == 7  # gcd 128
    assert unet_depth_for(512, 512, max_depth=8) == 8


def test_dropout_in_inner_blocks_as_the_reference():
    g = UnetGenerator(1, 1, depth=7, ngf=4)
    assert g.dropout_levels == [4, 5]  # the two 8*ngf -> 8*ngf blocks above the innermost (unet_128)
    n_dropout = sum(type(m).__name__ == "LayoutIndependentDropout" for m in g.modules())
    assert n_dropout == 2
    assert UnetGenerator(1, 1, depth=5, ngf=4).dropout_levels == [3]
    assert UnetGenerator(1, 1, depth=5, ngf=4, use_dropout=False).dropout_levels == []


def test_dropout_mask_is_layout_independent_and_matches_nn_dropout():
    g = UnetGenerator(1, 1, depth=5, ngf=4)
    drop = next(m for m in g.modules() if type(m).__name__ == "LayoutIndependentDropout")
    x = torch.randn(2, 8, 4, 4)
    torch.manual_seed(3)
    ref = torch.nn.functional.dropout(x, 0.5, True)
    torch.manual_seed(3)
    ours = drop(x.contiguous(memory_format=torch.channels_last))
    assert torch.equal(ref, ours)


def test_size_check_names_the_sizes():
    check_unet_input_size(128, 128, 7)
    with pytest.raises(ValueError, match=r"depth 7.*2\^7 = 128.*100x128.*height 100"):
        check_unet_input_size(100, 128, 7)
    with pytest.raises(ValueError, match="width 96"):
        check_unet_input_size(128, 96, 6)
    with pytest.raises(ValueError, match="100x100"):
        unet_depth_for(100, 100)
