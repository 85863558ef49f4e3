"""Each translation method's parameters reach the library that does the work, and each method is
fitted on the data it declares (training data only).

The classical methods are checked against OpenCV called here by hand with the same settings (a
parameter dropped on its way gives OpenCV's or the method's default, and another image). The
learned ones are fitted for one tiny epoch with spies on ``torch.optim.Adam`` and
``torch.nn.Conv2d``: the learning rate, beta1 and the widths ngf / ndf are what torch received, and
the loss table has n_epochs + n_epochs_decay rows.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch

from night_pipeline.translation.registry import build_translator

RNG = np.random.default_rng(0)
DAY = [
    cv2.GaussianBlur(RNG.uniform(0, 255, (32, 32)).astype(np.float32), (0, 0), 1.5).astype(np.uint8)
    for _ in range(4)
]
NIGHT = [(d.astype(np.float32) ** 1.3 / 255**0.3 / 5).astype(np.uint8) for d in DAY]  # dark, non-linear


def _convert(name: str, params: dict, fit: bool = False) -> np.ndarray:
    t = build_translator(name, params, device="cpu")
    if fit:
        t.fit(NIGHT, DAY)
    return np.asarray(t.convert([NIGHT[0]])[0])


@pytest.mark.parametrize(("clip", "tiles"), [(2.0, [8, 8]), (4.0, [2, 2]), (0.5, [4, 2])])
def test_clahe_is_opencvs_clahe_with_the_parameters_given(clip, tiles):
    expected = cv2.createCLAHE(clipLimit=clip, tileGridSize=tuple(tiles)).apply(NIGHT[0])
    assert np.array_equal(_convert("clahe", {"clip_limit": clip, "tile_grid_size": tiles}), expected)


@pytest.mark.parametrize(("gamma", "clip", "tiles"), [(0.5, 2.0, [8, 8]), (0.8, 3.0, [2, 4])])
def test_gamma_clahe_is_a_gamma_curve_then_opencvs_clahe(gamma, clip, tiles):
    lut = np.clip(np.round(255.0 * (np.arange(256) / 255.0) ** gamma), 0, 255).astype(np.uint8)
    expected = cv2.createCLAHE(clipLimit=clip, tileGridSize=tuple(tiles)).apply(lut[NIGHT[0]])
    got = _convert("gamma_clahe", {"gamma": gamma, "clip_limit": clip, "tile_grid_size": tiles})
    assert np.abs(got.astype(int) - expected.astype(int)).max() <= 1  # the LUT's rounding at most
    other = _convert("gamma_clahe", {"gamma": 1.0, "clip_limit": clip, "tile_grid_size": tiles})
    assert np.abs(other.astype(int) - expected.astype(int)).max() > 5  # and gamma itself matters


def test_histogram_matchings_fit_mode_changes_the_curve():
    cdf = _convert("histogram_matching", {"fit_mode": "cdf"}, fit=True)
    ls = _convert("histogram_matching", {"fit_mode": "least_squares"}, fit=True)
    assert cdf.mean() > 2 * NIGHT[0].mean() and ls.mean() > 2 * NIGHT[0].mean()  # both brighten
    assert not np.array_equal(cdf, ls)


class _Seen:
    def __init__(self, monkeypatch):
        self.adam: list[dict] = []
        self.convs: list[tuple[int, int]] = []
        real_adam, real_conv = torch.optim.Adam, torch.nn.Conv2d.__init__
        seen = self

        class Adam(real_adam):
            def __init__(self, params, lr=1e-3, betas=(0.9, 0.999), **kw):
                seen.adam.append({"lr": lr, "betas": tuple(betas)})
                super().__init__(params, lr=lr, betas=betas, **kw)

        def conv(self_, in_channels, out_channels, *a, **kw):
            seen.convs.append((int(in_channels), int(out_channels)))
            real_conv(self_, in_channels, out_channels, *a, **kw)

        monkeypatch.setattr(torch.optim, "Adam", Adam)
        monkeypatch.setattr(torch.nn.Conv2d, "__init__", conv)


TINY = {"n_epochs": 1, "n_epochs_decay": 1, "batch_size": 2, "num_threads": 1, "lr": 3e-4, "beta1": 0.7}
LEARNED = {
    "patch_pix2pix": {"image_size": 32, "ngf": 4, "ndf": 6, "n_layers_d": 2, **TINY},
    "global_pix2pix": {"frame_size": [32, 32], "ngf": 4, "ndf": 6, "n_layers_d": 2, **TINY},
    "todaygan": {
        "frame_size": [32, 32],
        "ngf": 4,
        "ndf": 6,
        "n_blocks": 2,
        "n_layers_d": 2,
        "n_outputs_d": 1,
        **TINY,
    },
}


@pytest.mark.parametrize("name", list(LEARNED))
def test_learned_methods_give_torch_their_rate_beta1_and_widths(name, monkeypatch, tmp_path):
    seen = _Seen(monkeypatch)
    t = build_translator(name, LEARNED[name], device="cpu", seed=0)
    losses = t.fit(NIGHT, DAY, checkpoint_dir=tmp_path)
    assert seen.adam and all(a == {"lr": 3e-4, "betas": (0.7, 0.999)} for a in seen.adam), seen.adam
    outs = {o for _, o in seen.convs}
    assert 4 in outs and 6 in outs, seen.convs  # the first generator and discriminator convolutions
    assert {i for i, _ in seen.convs} >= {1}  # one-channel (grey) input
    assert len(losses["epoch"].unique()) == 2  # n_epochs 1 + n_epochs_decay 1
