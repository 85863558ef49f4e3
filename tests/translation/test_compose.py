import numpy as np
import pytest

from night_pipeline.translation.compose import crop_patches, paste_patches


def test_crop_then_paste_round_trip_and_overlap():
    frame = np.arange(20 * 30, dtype=np.uint16).reshape(20, 30).astype(np.uint8)
    origins = [(0, 0), (22, 12), (4, 2)]
    patches = crop_patches(frame, origins, 8)
    assert patches[1].shape == (8, 8) and patches[1][0, 0] == frame[12, 22]
    assert np.array_equal(paste_patches(frame, patches, origins), frame)
    white = [np.full((8, 8), 255, np.uint8), np.zeros((8, 8), np.uint8)]
    out = paste_patches(frame, white, [(0, 0), (4, 4)])
    assert out[0, 0] == 255 and out[5, 5] == 0 and out[10, 20] == frame[10, 20]
    assert frame[0, 0] == 0  # input untouched


def test_windows_outside_the_frame_are_errors():
    frame = np.zeros((20, 30), np.uint8)
    with pytest.raises(ValueError, match=r"patch 0 at \(x0=25, y0=0\)"):
        crop_patches(frame, [(25, 0)], 8)
    with pytest.raises(ValueError, match="2 patches but 1 origins"):
        paste_patches(frame, [frame[:4, :4], frame[:4, :4]], [(0, 0)])


def test_loss_curve_figure_draws_every_loss():
    import pandas as pd

    from night_pipeline.translation.report import loss_curve_figure

    table = pd.DataFrame(
        {
            "epoch": [0, 1, 2],
            "lr": [2e-4, 1e-4, 5e-5],
            "loss_D": [0.7, 0.6, 0.5],
            "loss_G_L1": [30.0, 20.0, 15.0],
        }
    )
    fig = loss_curve_figure(table, "patch_pix2pix")
    assert [line.get_label() for line in fig.axes[0].get_lines()] == ["loss_D", "loss_G_L1"]
    assert fig.axes[0].get_title() == "patch_pix2pix"
    empty = loss_curve_figure(pd.DataFrame([{"epoch": 0}]))
    assert empty.axes[0].texts
