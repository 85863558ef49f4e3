"""The training scaffold the four loops share: RNG state, atomic checkpoints, epoch batches."""

from __future__ import annotations

import random

import numpy as np
import torch

from night_pipeline.training import epoch_batches, rng_state, save_atomic, set_rng_state, torch_threads


def _draws():
    return torch.rand(2).tolist(), np.random.rand(2).tolist(), [random.random() for _ in range(2)]  # noqa: NPY002


def test_a_saved_rng_state_replays_every_generator():
    state = rng_state()
    first = _draws()
    _draws()
    set_rng_state(state)
    assert _draws() == first


def test_an_older_checkpoint_with_torch_state_only_still_restores_it():
    state = {"torch": torch.get_rng_state(), "cuda": torch.tensor([], dtype=torch.uint8)}
    first = torch.rand(3)
    set_rng_state(state)
    assert torch.equal(torch.rand(3), first)


def test_epoch_batches_are_full_seeded_and_differ_by_epoch():
    a = epoch_batches(5, steps=4, batch_size=3, seed=7, epoch=1)
    assert a == epoch_batches(5, steps=4, batch_size=3, seed=7, epoch=1)
    assert a != epoch_batches(5, steps=4, batch_size=3, seed=7, epoch=2)
    assert [len(b) for b in a] == [3, 3, 3, 3]
    flat = [i for b in a for i in b]
    assert sorted(flat[:5]) == [0, 1, 2, 3, 4]  # each pass is a permutation of the items


def test_save_atomic_leaves_the_checkpoint_and_no_temporary(tmp_path):
    path = tmp_path / "ckpt" / "last.pt"
    save_atomic({"epoch": 3}, path)
    assert torch.load(path, weights_only=True) == {"epoch": 3}
    assert [p.name for p in path.parent.iterdir()] == ["last.pt"]


def test_equal_states_saved_twice_are_equal_bytes(tmp_path):
    """The same config gives the same artefacts, byte for byte: nothing of the temporary name (nor
    of the path) ends up inside the checkpoint."""
    state = {"weight": torch.arange(6.0).reshape(2, 3), "epoch": 2}
    save_atomic(state, tmp_path / "a" / "model.pt")
    save_atomic(state, tmp_path / "b" / "other.pt")
    assert (tmp_path / "a" / "model.pt").read_bytes() == (tmp_path / "b" / "other.pt").read_bytes()
    assert torch.equal(torch.load(tmp_path / "b" / "other.pt")["weight"], state["weight"])


def test_torch_threads_restores_the_count():
    before = torch.get_num_threads()
    with torch_threads(1):
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == before
