import pytest
import torch

from night_pipeline.translation.augment import jitter_flip_pairs
from night_pipeline.translation.image_pool import ImagePool
from night_pipeline.translation.losses import (
    cycle_loss,
    relativistic_lsgan_d_loss,
    relativistic_lsgan_g_loss,
    vanilla_gan_loss,
)
from night_pipeline.translation.schedule import epoch_rates, lr_factor, make_scheduler


def test_every_epoch_rate_and_last_positive():
    rates = epoch_rates(2e-4, 3, 3)
    assert rates == pytest.approx([2e-4, 2e-4, 2e-4, 1.5e-4, 1e-4, 0.5e-4])
    assert rates[-1] > 0
    thesis = epoch_rates(2e-4, 200, 200)
    assert len(thesis) == 400 and min(thesis) == pytest.approx(2e-4 / 201) and thesis[199] == 2e-4
    assert all(a >= b for a, b in zip(thesis, thesis[1:], strict=False))


def test_scheduler_stepped_after_each_epoch_gives_those_rates():
    opt = torch.optim.Adam([torch.nn.Parameter(torch.zeros(1))], lr=2e-4)
    sched = make_scheduler(opt, 2, 4)
    seen = []
    for _ in range(6):
        seen.append(opt.param_groups[0]["lr"])
        opt.step()
        sched.step()
    assert seen == pytest.approx(epoch_rates(2e-4, 2, 4))
    assert lr_factor(5, 2, 4) == pytest.approx(1 / 5)


def test_relativistic_lsgan_against_hand_computation():
    r, f = torch.tensor([1.0, 2.0]), torch.tensor([0.0, 0.5])
    # mean f = 0.25, mean r = 1.5
    # D: 0.5 * (mean((r - .25 - 1)^2) + mean((f - 1.5 + 1)^2)) = 0.5 * (0.3125 + 0.125)
    assert float(relativistic_lsgan_d_loss(r, f)) == pytest.approx(0.21875)
    # G: 0.5 * (mean((f - 1.5 - 1)^2) + mean((r - .25 + 1)^2)) = 0.5 * (5.125 + 5.3125)
    assert float(relativistic_lsgan_g_loss(r, f)) == pytest.approx(5.21875)
    # several output maps are summed
    assert float(relativistic_lsgan_d_loss([r, r], [f, f])) == pytest.approx(2 * 0.21875)


def test_cycle_loss_against_hand_computation():
    rec, orig = torch.tensor([0.0, 0.5, 3.0]), torch.zeros(3)
    # SmoothL1: 0, 0.5 * 0.5^2 = 0.125, 3 - 0.5 = 2.5 -> mean 0.875, x10
    assert float(cycle_loss(rec, orig)) == pytest.approx(8.75)
    assert float(cycle_loss(rec, orig, weight=1.0)) == pytest.approx(0.875)


def test_vanilla_gan_loss_is_bce_with_logits():
    logits = torch.tensor([0.0, 2.0])
    assert float(vanilla_gan_loss(logits, True)) == pytest.approx(
        float(torch.nn.functional.softplus(-logits).mean())
    )
    assert float(vanilla_gan_loss(logits, False)) == pytest.approx(
        float(torch.nn.functional.softplus(logits).mean())
    )


def test_image_pool_fills_then_swaps():
    pool = ImagePool(size=3, seed=0)
    imgs = [torch.full((1, 1, 2, 2), float(i)) for i in range(20)]
    for i in range(3):
        assert torch.equal(pool.query(imgs[i]), imgs[i])  # filling: returned as is
    returned = [float(pool.query(imgs[i])[0, 0, 0, 0]) for i in range(3, 20)]
    assert len(pool.images) == 3
    assert any(v != i for v, i in zip(returned, range(3, 20), strict=True))  # some stored images came back
    assert any(v == i for v, i in zip(returned, range(3, 20), strict=True))  # some new ones passed through
    assert all(v <= i for v, i in zip(returned, range(3, 20), strict=True))  # only images already seen
    stored = sorted(float(t[0, 0, 0, 0]) for t in pool.images)
    assert len(set(stored)) == 3


def test_image_pool_batch_zero_size_and_state_round_trip():
    assert torch.equal(ImagePool(0).query(torch.ones(2, 1, 2, 2)), torch.ones(2, 1, 2, 2))
    a, b = ImagePool(2, seed=5), ImagePool(2, seed=99)
    for i in range(4):
        a.query(torch.full((2, 1, 1, 1), float(i)))
    b.load_state_dict(a.state_dict())
    x = torch.full((2, 1, 1, 1), 9.0)
    assert torch.equal(a.query(x), b.query(x))
    assert a.query(torch.zeros(5, 1, 1, 1)).shape == (5, 1, 1, 1)


def test_same_jitter_and_flip_on_both_sides():
    gen = torch.Generator().manual_seed(0)
    night = torch.rand(6, 1, 16, 16) * 2 - 1
    day = -night  # a pixelwise function of the night patch: must survive identical transforms
    a, b = jitter_flip_pairs(night, day, load_size=20, flip=True, generator=gen)
    assert a.shape == night.shape and torch.allclose(b, -a, atol=1e-6)
    assert not torch.allclose(a, night)
    a2, b2 = jitter_flip_pairs(night, day, load_size=None, flip=True, generator=gen)
    flipped = [torch.equal(a2[i], night[i].flip(-1)) for i in range(6)]
    same = [torch.equal(a2[i], night[i]) for i in range(6)]
    assert all(f or s for f, s in zip(flipped, same, strict=True)) and any(flipped)
    assert torch.equal(b2, -a2)
