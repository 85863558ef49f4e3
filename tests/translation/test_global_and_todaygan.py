import numpy as np
import pytest
import torch

from night_pipeline.translation import GlobalPix2Pix, ToDayGAN, load_translator, warp_day_onto_night
from night_pipeline.translation.pix2pix_trainer import CHECKPOINT_FILE
from night_pipeline.translation.todaygan import sample_order

TINY_GLOBAL = {
    "frame_size": [32, 32],
    "ngf": 4,
    "ndf": 4,
    "n_epochs": 1,
    "n_epochs_decay": 1,
    "batch_size": 2,
    "num_threads": 1,
}
TINY_TODAYGAN = {
    "frame_size": [32, 32],
    "ngf": 4,
    "ndf": 4,
    "n_blocks": 2,
    "n_layers_d": 3,
    "n_outputs_d": 2,
    "n_epochs": 1,
    "n_epochs_decay": 2,
    "num_threads": 1,
    "pool_size": 2,
}


def frames(n: int, h: int, w: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, size=(n, h, w)).astype(np.uint8)


@pytest.mark.parametrize("fit_mode", ["resize", "pad"])
def test_global_pix2pix_keeps_frame_sizes(fit_mode, tmp_path):
    night, day = frames(3, 24, 30, 0), frames(3, 24, 30, 1)
    t = GlobalPix2Pix({**TINY_GLOBAL, "fit_mode": fit_mode}, device="cpu", seed=0)
    table = t.fit(night, day)
    assert len(table) == 2 and table["lr"].iloc[-1] > 0
    out = t.convert(night)
    assert out.shape == night.shape and out.dtype == np.uint8
    t.save(tmp_path / "g")
    assert np.array_equal(load_translator(tmp_path / "g", device="cpu").convert(night), out)


def test_global_pix2pix_size_checked_before_training():
    with pytest.raises(ValueError, match=r"2\^7 = 128.*500x640.*height 500"):
        GlobalPix2Pix({"frame_size": [640, 500], "depth": 7})
    t = GlobalPix2Pix({**TINY_GLOBAL, "fit_mode": "pad"}, device="cpu")
    with pytest.raises(ValueError, match=r"40x40.*larger than frame_size 32x32"):
        t.fit(frames(2, 40, 40, 0), frames(2, 40, 40, 1))
    assert GlobalPix2Pix({"frame_size": [640, 512]}).model_depth() == 7
    assert GlobalPix2Pix({"frame_size": [256, 256]}).model_depth() == 8


def test_warp_day_onto_night_recovers_a_shift():
    day = np.zeros((20, 30), np.uint8)
    day[5:10, 5:10] = 200
    h = [1, 0, 3, 0, 1, 2, 0, 0, 1]  # day (x, y) -> night (x + 3, y + 2)
    warped, valid = warp_day_onto_night(day, h, (20, 30))
    assert warped[7:12, 8:13].min() == 200 and warped[:7].max() == 0
    assert not valid[:2].any() and valid[2:, 3:].all()


def test_todaygan_fit_convert_save_load(tmp_path):
    night, day = frames(3, 40, 40, 0), frames(5, 32, 32, 1)  # unpaired: other counts and sizes
    t = ToDayGAN(TINY_TODAYGAN, device="cpu", seed=0)
    table = t.fit(night, day)
    assert list(table["epoch"]) == [0, 1, 2]
    assert table["lr"].tolist() == pytest.approx([2e-4, 2e-4 * 2 / 3, 2e-4 / 3])
    assert (table["steps"] == 5).all() and (table["loss_cycle"] > 0).all()
    out = t.convert(night)
    assert out.shape == night.shape and out.dtype == np.uint8
    assert np.array_equal(out, t.convert(night))
    t.save(tmp_path / "t")
    assert np.array_equal(load_translator(tmp_path / "t", device="cpu").convert(night), out)


def test_todaygan_resume_after_a_kill_equals_the_uninterrupted_run(tmp_path):
    night, day = frames(3, 32, 32, 0), frames(4, 32, 32, 1)
    full = ToDayGAN(TINY_TODAYGAN, device="cpu", seed=2)
    full_table = full.fit(night, day, checkpoint_dir=tmp_path / "full")

    def kill(epoch: int, step: int) -> None:
        if (epoch, step) == (1, 2):
            raise KeyboardInterrupt

    run = ToDayGAN(TINY_TODAYGAN, device="cpu", seed=2)
    with pytest.raises(KeyboardInterrupt):
        run.fit(night, day, checkpoint_dir=tmp_path / "k", on_step=kill)
    assert torch.load(tmp_path / "k" / CHECKPOINT_FILE, weights_only=False)["epoch"] == 1
    resumed = ToDayGAN(TINY_TODAYGAN, device="cpu", seed=2)
    table = resumed.fit(night, day, checkpoint_dir=tmp_path / "k")
    assert table.equals(full_table)  # no wall time in the table: a resumed fit gives the same bytes
    a, b = full.G.state_dict(), resumed.G.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    a, b = full.D.state_dict(), resumed.D.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_sample_order_covers_every_frame_before_repeating():
    gen = torch.Generator().manual_seed(0)
    order = sample_order(5, 12, gen)
    assert (
        len(order) == 12
        and sorted(order[:5].tolist()) == list(range(5))
        and sorted(order[5:10].tolist()) == list(range(5))
    )
    assert len(set(sample_order(10, 4, gen).tolist())) == 4


def test_todaygan_frame_size_checked():
    with pytest.raises(ValueError, match="30x32"):
        ToDayGAN({"frame_size": [30, 32]})
