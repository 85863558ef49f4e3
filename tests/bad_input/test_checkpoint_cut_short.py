"""A checkpoint cut short (a copy interrupted, a disk that filled), an empty file and a whole
pickled model where tensors belong: each read fails naming the file, the parameter and what
the file is, instead of torch's "failed finding central directory" or "Unsupported global"."""

import pytest
import torch

from night_pipeline.checkpoints import CheckpointError, read_checkpoint

PARAMETER = "segmentation.models.detector.model.pretrained_weights"


def test_a_checkpoint_cut_in_half_is_named_cut_short(tmp_path):
    whole = tmp_path / "whole.pth"
    torch.save({"weight": torch.zeros(64, 64)}, whole)
    cut = tmp_path / "cut.pth"
    data = whole.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    assert read_checkpoint(whole, PARAMETER)["weight"].shape == (64, 64)
    with pytest.raises(CheckpointError) as err:
        read_checkpoint(cut, PARAMETER)
    assert str(err.value).startswith(
        f"{PARAMETER}: checkpoint '{cut}' is not a torch checkpoint: a zip archive of "
        f"{len(data) // 2:,} bytes (torch's format), cut short (no end of archive); torch said "
    )


def test_an_empty_file(tmp_path):
    empty = tmp_path / "empty.pth"
    empty.write_bytes(b"")
    with pytest.raises(
        CheckpointError,
        match=rf"^{PARAMETER}: checkpoint '.*empty.pth' is not a torch "
        r"checkpoint: an empty file; torch said EOFError",
    ):
        read_checkpoint(empty, PARAMETER)


def test_a_whole_pickled_model_says_to_save_its_state_dict(tmp_path):
    model = tmp_path / "model.pth"
    torch.save(torch.nn.Linear(2, 2), model)
    with pytest.raises(
        CheckpointError,
        match=r"holding a pickled object, not only tensors \(save its "
        r"state_dict\(\) instead\); torch said UnpicklingError",
    ):
        read_checkpoint(model, PARAMETER)
