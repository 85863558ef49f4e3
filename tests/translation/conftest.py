import numpy as np
import pytest

TINY_PIX2PIX = {
    "image_size": 32,
    "ngf": 4,
    "ndf": 4,
    "n_epochs": 2,
    "n_epochs_decay": 2,
    "batch_size": 2,
    "num_threads": 1,
}


@pytest.fixture
def tiny_pix2pix_params() -> dict:
    return dict(TINY_PIX2PIX)


@pytest.fixture
def toy_pairs() -> tuple[np.ndarray, np.ndarray]:
    """Four 32x32 night/day pairs: a bright square on a background, the night version dark."""
    rng = np.random.default_rng(0)
    day = rng.integers(90, 130, size=(4, 32, 32)).astype(np.uint8)
    for i in range(4):
        day[i, 8 + i : 20 + i, 6:18] = 220
    night = (day.astype(np.float32) * 0.25 + rng.normal(0, 2, day.shape)).clip(0, 255).astype(np.uint8)
    return night, day
