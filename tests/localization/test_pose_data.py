import numpy as np
import pandas as pd
import pytest
import torch

from night_pipeline.ingestion.sources import list_cambridge
from night_pipeline.localization.data import FrameInputs, FrameSource, PoseFrameDataset


def test_crops_standardisation_and_masking(toy):
    frames = toy["frame_index"][toy["frame_index"]["traversal"] == "day_1"]
    source = FrameSource(toy["root"], masks=toy["masks"])
    unmasked = FrameInputs([120.0], [60.0], resize_height=32, crop=24)
    test_ut = PoseFrameDataset(frames, source, unmasked)
    test_mt = PoseFrameDataset(frames, source, FrameInputs([120.0], [60.0], 32, 24, masked=True))
    ut, mt = test_ut[0], test_mt[0]  # frame 0 carries a 'car'
    assert ut["image"].shape == (1, 24, 24) and ut["pose"].shape == (7,)
    assert ut["masked_fraction"] == mt["masked_fraction"] > 0
    # masked pixels are exactly zero after standardisation, the others are unchanged
    image, mask = test_ut.load_resized(0)
    top, left = (32 - 24) // 2, (image.shape[1] - 24) // 2
    crop_mask = torch.from_numpy(mask[top : top + 24, left : left + 24])
    assert ut["masked_fraction"] == pytest.approx(float(crop_mask.float().mean()))
    assert torch.all(mt["image"][0][crop_mask] == 0)
    assert torch.equal(mt["image"][0][~crop_mask], ut["image"][0][~crop_mask])
    expected = (image[top : top + 24, left : left + 24].astype(np.float32) - 120.0) / 60.0
    np.testing.assert_allclose(ut["image"][0].numpy(), expected, rtol=1e-6)
    # training crops are random but seeded by (seed, epoch, frame)
    train = PoseFrameDataset(frames, source, unmasked, train=True, seed=3)
    a, b = train[1]["image"], train[1]["image"]
    assert torch.equal(a, b)
    crops = {train[1]["image"].numpy().tobytes()}
    for epoch in range(1, 6):
        train.epoch = epoch
        crops.add(train[1]["image"].numpy().tobytes())
    assert len(crops) > 1


def test_missing_masks_and_oversized_crops_are_reported(toy):
    frames = toy["frame_index"].iloc[:3]
    with pytest.raises(ValueError, match="no dynamic mask"):
        PoseFrameDataset(
            frames,
            FrameSource(toy["root"], masks={frames["frame_id"].iloc[0]: np.zeros((40, 48))}),
            FrameInputs(resize_height=32, crop=24, masked=True),
        )
    ds = PoseFrameDataset(frames, FrameSource(toy["root"]), FrameInputs(resize_height=16, crop=24))
    with pytest.raises(ValueError, match="larger than the resized frame"):
        ds[0]


def test_cambridge_reader_feeds_the_training_dataset(tmp_path):
    """A tiny Cambridge Landmarks scene, listed by the ingestion reader, as training inputs."""
    import cv2

    lines = ["Visual Landmark Dataset V1", "ImageFile, Camera Position [X Y Z W P Q R]", ""]
    for i in range(3):
        rel = f"seq1/frame{i:05d}.png"
        (tmp_path / "seq1").mkdir(exist_ok=True)
        cv2.imwrite(str(tmp_path / rel), np.full((60, 80, 3), 40 * i + 20, np.uint8))
        lines.append(f"{rel} {i}.0 {2 * i}.0 1.5 0.9 0.1 0.2 0.3")
    (tmp_path / "dataset_train.txt").write_text("\n".join(lines) + "\n")
    listing, rejected, splits = list_cambridge(tmp_path)
    assert not rejected and splits == {"seq1": "train"}
    inputs = FrameInputs([100.0, 100.0, 100.0], [50.0, 50.0, 50.0], 32, 24)
    ds = PoseFrameDataset(listing, FrameSource(tmp_path), inputs, train=True)
    item = ds[2]
    assert item["image"].shape == (3, 24, 24)
    q = np.array([0.9, -0.1, -0.2, -0.3]) / np.linalg.norm([0.9, 0.1, 0.2, 0.3])  # R_wc = R_cw^T
    np.testing.assert_allclose(item["pose"].numpy(), [2.0, 4.0, 1.5, *q], rtol=1e-5)
    np.testing.assert_allclose(item["image"].numpy(), (100 - 100.0) / 50.0)
    assert np.isnan(item["masked_fraction"])  # no masks given


def test_frames_without_pose_are_rejected(toy):
    frames = toy["frame_index"].iloc[:2].copy()
    frames.loc[frames.index[1], "qw"] = np.nan
    with pytest.raises(ValueError, match="without a pose"):
        PoseFrameDataset(
            pd.DataFrame(frames), FrameSource(toy["root"]), FrameInputs(resize_height=32, crop=24)
        )
