"""RoI Align for torchvision's Mask R-CNN with its CPU work spread over torch's threads.

torchvision's CPU kernel of ``roi_align``'s backward runs on one thread whatever
``torch.get_num_threads()`` says; training the detector from scratch on two cores, it took a quarter
of a step's operator time while the second core waited (``benchmarks/detector_training.py``). Channels are
independent in the kernel, so here each thread runs torchvision's own backward kernel on a slice of
the channels: every value is summed in the order of a single call, and outputs and gradients are
bit-identical to ``torchvision.ops.MultiScaleRoIAlign``'s. The forward (cheap: it reads only the
sampled points) is torchvision's call; other devices use torchvision's op as it is.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import torch
from torch import Tensor
from torchvision.ops import MultiScaleRoIAlign, roi_align

# torchvision's own steps of MultiScaleRoIAlign.forward (private, so that the levels, scales and
# roi format are exactly its own)
from torchvision.ops.poolers import _convert_to_roi_format, _filter_input, _setup_scales


def _by_channels(kernel: Callable[[Tensor], Tensor], x: Tensor) -> Tensor:
    """``kernel`` (channels of its input -> the same channels of its output, along dim 1) over
    slices of ``x``'s channels, one per torch thread, concatenated."""
    parts = min(torch.get_num_threads(), x.shape[1])
    if parts < 2:
        return kernel(x)
    slices = [s.contiguous() for s in torch.tensor_split(x, parts, dim=1)]
    with ThreadPoolExecutor(parts - 1) as pool:  # torch's ops release the GIL
        rest = [pool.submit(kernel, s) for s in slices[1:]]
        first = kernel(slices[0])  # on this thread meanwhile
        return torch.cat([first, *(f.result() for f in rest)], dim=1)


class _RoIAlignByChannels(torch.autograd.Function):
    @staticmethod
    def forward(ctx, features, rois, settings):
        spatial_scale, (height, width), sampling_ratio = settings
        ctx.save_for_backward(rois)
        ctx.settings = (spatial_scale, height, width, sampling_ratio, features.shape)
        # the forward reads only the sampled points: cheap, left on one call
        return torch.ops.torchvision.roi_align(
            features, rois, spatial_scale, height, width, sampling_ratio, False
        )

    @staticmethod
    def backward(ctx, grad):
        (rois,) = ctx.saved_tensors
        spatial_scale, height, width, sampling_ratio, (n, _, h, w) = ctx.settings
        grad_features = _by_channels(
            lambda g: torch.ops.torchvision._roi_align_backward(
                g, rois, spatial_scale, height, width, n, g.shape[1], h, w, sampling_ratio, False
            ),
            grad,
        )
        return grad_features, None, None


def roi_align_by_channels(
    features: Tensor, rois: Tensor, spatial_scale: float, output_size: tuple[int, int], sampling_ratio: int
) -> Tensor:
    """``torchvision.ops.roi_align`` (``aligned=False``, as Mask R-CNN pools) of ``rois`` (K, 5),
    its gradient computed over torch's threads on CPU."""
    if features.device.type != "cpu":
        return roi_align(features, rois, output_size, spatial_scale, sampling_ratio)
    return _RoIAlignByChannels.apply(features, rois, (spatial_scale, tuple(output_size), sampling_ratio))


class ThreadedMultiScaleRoIAlign(MultiScaleRoIAlign):
    """``MultiScaleRoIAlign`` whose gradient runs over torch's threads (same arguments, same results)."""

    def forward(
        self, x: dict[str, Tensor], boxes: list[Tensor], image_shapes: list[tuple[int, int]]
    ) -> Tensor:
        features = _filter_input(x, self.featmap_names)
        if self.scales is None or self.map_levels is None:
            self.scales, self.map_levels = _setup_scales(
                features, image_shapes, self.canonical_scale, self.canonical_level
            )
        rois = _convert_to_roi_format(boxes)
        levels = self.map_levels(boxes)  # all 0 for a single level
        result = features[0].new_zeros((len(rois), features[0].shape[1], *self.output_size))
        for level, (feature, scale) in enumerate(zip(features, self.scales, strict=True)):
            index = torch.where(levels == level)[0]
            result[index] = roi_align_by_channels(
                feature, rois[index], scale, self.output_size, self.sampling_ratio
            )
        return result


def thread_roi_pooling(model: torch.nn.Module) -> torch.nn.Module:
    """``model`` (a torchvision Mask R-CNN) with its box and mask poolers replaced by
    :class:`ThreadedMultiScaleRoIAlign` of the same settings (poolers hold no weights)."""
    heads = model.roi_heads
    for name in ("box_roi_pool", "mask_roi_pool"):
        pool = getattr(heads, name, None)
        if type(pool) is MultiScaleRoIAlign:
            threaded = ThreadedMultiScaleRoIAlign(
                pool.featmap_names,
                pool.output_size,
                pool.sampling_ratio,
                canonical_scale=pool.canonical_scale,
                canonical_level=pool.canonical_level,
            )
            setattr(heads, name, threaded)
    return model
