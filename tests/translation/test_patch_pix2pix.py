import numpy as np
import pytest
import torch
import torch.nn.functional as F

from night_pipeline.translation import PatchPix2Pix, build_translator, load_translator, resolve_device
from night_pipeline.translation.base import to_tensor
from night_pipeline.translation.pix2pix_trainer import CHECKPOINT_FILE, Pix2PixConfig, Pix2PixTrainer
from night_pipeline.translation.schedule import epoch_rates


class Killed(Exception):
    pass


def test_device_from_one_parameter():
    assert resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")


def test_one_training_step_lowers_l1_on_a_fixed_toy_pair(toy_pairs):
    night, day = toy_pairs
    trainer = Pix2PixTrainer(Pix2PixConfig(depth=5, ngf=4, ndf=4, use_dropout=False, seed=0), "cpu")
    a, b = to_tensor(list(night[:1]), 1), to_tensor(list(day[:1]), 1)

    def l1() -> float:
        with torch.no_grad():
            return float(F.l1_loss(trainer.G(a), b))

    before = l1()
    losses = trainer.train_step(a, b)
    assert float(losses["loss_G_L1"]) == pytest.approx(100 * before, rel=1e-4)
    assert l1() < before


def test_fit_loss_table_and_every_epoch_rate(tiny_pix2pix_params, toy_pairs):
    night, day = toy_pairs
    t = PatchPix2Pix(tiny_pix2pix_params, device="cpu", seed=1)
    table = t.fit(night, day)
    assert list(table["epoch"]) == [0, 1, 2, 3]
    assert list(table["lr"]) == pytest.approx(epoch_rates(2e-4, 2, 2))
    assert table["lr"].iloc[-1] > 0
    assert {"loss_D", "loss_G_GAN", "loss_G_L1"} <= set(table.columns)
    assert (table["steps"] == 2).all()


def test_convert_shape_dtype_and_repeatable_inference(tiny_pix2pix_params, toy_pairs):
    night, day = toy_pairs
    t = PatchPix2Pix(tiny_pix2pix_params, device="cpu", seed=1)
    t.fit(night, day)
    out = t.convert(night)
    assert out.shape == night.shape and out.dtype == np.uint8
    assert np.array_equal(out, t.convert(night))
    as_list = t.convert(list(night[:2]))
    assert isinstance(as_list, list) and np.array_equal(as_list[0], out[0])

    t.params["inference_mode"] = "train"  # dropout and batch statistics on, as in the pix2pix paper
    buffers = {k: v.clone() for k, v in t.generator.named_buffers()}
    first, again, other = t.convert(night, seed=7), t.convert(night, seed=7), t.convert(night, seed=8)
    assert np.array_equal(first, again)
    assert not np.array_equal(first, other)
    assert all(torch.equal(v, buffers[k]) for k, v in t.generator.named_buffers())  # model left untouched


def test_save_load_round_trip(tiny_pix2pix_params, toy_pairs, tmp_path):
    night, day = toy_pairs
    t = build_translator("patch_pix2pix", tiny_pix2pix_params, device="cpu", seed=3)
    t.fit(night, day)
    t.save(tmp_path / "model")
    assert sorted(p.name for p in (tmp_path / "model").iterdir()) == ["generator.pt", "translator.json"]
    loaded = load_translator(tmp_path / "model", device="cpu")
    assert isinstance(loaded, PatchPix2Pix) and loaded.params == t.params
    assert np.array_equal(loaded.convert(night), t.convert(night))


def test_resume_after_a_kill_equals_the_uninterrupted_run(tiny_pix2pix_params, toy_pairs, tmp_path):
    night, day = toy_pairs
    params = {**tiny_pix2pix_params, "load_size": 36}  # jitter too, so the data RNG must resume exactly
    full = PatchPix2Pix(params, device="cpu", seed=5)
    full_table = full.fit(night, day, checkpoint_dir=tmp_path / "full")

    def kill(epoch: int, step: int) -> None:
        if (epoch, step) == (2, 0):
            raise Killed

    run = PatchPix2Pix(params, device="cpu", seed=5)
    with pytest.raises(Killed):
        run.fit(night, day, checkpoint_dir=tmp_path / "killed", on_step=kill)
    saved = torch.load(tmp_path / "killed" / CHECKPOINT_FILE, weights_only=False)
    assert saved["trainer"]["epoch"] == 2
    assert not [p for p in (tmp_path / "killed").iterdir() if p.name != CHECKPOINT_FILE]  # no temp files left

    resumed = PatchPix2Pix(params, device="cpu", seed=5)
    table = resumed.fit(night, day, checkpoint_dir=tmp_path / "killed")
    assert table.equals(full_table)  # no wall time in the table: a resumed fit gives the same bytes
    for name in ("G", "D"):
        a = getattr(full.trainer, name).state_dict()
        b = getattr(resumed.trainer, name).state_dict()
        assert all(torch.equal(a[k], b[k]) for k in a), name
    assert (
        resumed.trainer.opt_G.state_dict()["state"][0]["step"]
        == full.trainer.opt_G.state_dict()["state"][0]["step"]
    )
    assert np.array_equal(resumed.convert(night), full.convert(night))

    # a finished run found again is not retrained
    again = PatchPix2Pix(params, device="cpu", seed=5)
    assert again.fit(night, day, checkpoint_dir=tmp_path / "killed").equals(full_table)


def test_size_checks_before_training(tiny_pix2pix_params, toy_pairs):
    with pytest.raises(ValueError, match=r"100x100"):
        PatchPix2Pix({**tiny_pix2pix_params, "image_size": 100})
    with pytest.raises(ValueError, match=r"2\^7 = 128.*96x96"):
        PatchPix2Pix({**tiny_pix2pix_params, "image_size": 96, "depth": 7})
    t = PatchPix2Pix(tiny_pix2pix_params, device="cpu")
    night, day = toy_pairs
    with pytest.raises(ValueError, match=r"night\[0\] is 16x16.*32x32"):
        t.fit(night[:, :16, :16], day[:, :16, :16])
    with pytest.raises(ValueError, match="pair 1"):
        t.fit(night, [day[0], day[1][:31]] + list(day[2:]))
    with pytest.raises(ValueError, match="Unknown parameter"):
        PatchPix2Pix({"ngf_typo": 3})
