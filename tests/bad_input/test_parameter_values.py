"""Parameter values a stage cannot use fail before any work, naming the parameter and what
it allows (they used to crash inside int(), run one process, or flip a sign silently)."""

import pytest

from night_pipeline.checks import ParameterError
from night_pipeline.ingestion.config import IngestionConfig
from night_pipeline.pairing.pairing import PairingConfig
from night_pipeline.parallel import ordered_map

ROOT = {"raw_root": "/data/raw"}


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"workers": "two"}, r'ingestion.workers must be an integer >= 1 or "auto", got \'two\''),
        ({"workers": 0}, r"ingestion.workers must be an integer >= 1"),
        ({"workers": -1}, r"ingestion.workers must be an integer >= 1"),
        ({"chunksize": 0}, r"ingestion.chunksize must be an integer >= 1, got 0"),
        ({"max_bad_fraction": 1.5}, r"ingestion.max_bad_fraction must be a number in \[0, 1\], got 1.5"),
        ({"max_pixels": 2.5}, r"ingestion.max_pixels must be an integer >= 1, got 2.5"),
        ({"format": "kitti"}, r"ingestion.format must be one of \['raw_layout', 'cambridge'\]"),
        ({"raw_root": None}, r"ingestion.raw_root is not set"),
        ({"max_bad_fracton": 0.1}, r"\['ingestion.max_bad_fracton'\] unknown"),
    ],
)
def test_ingestion_parameters_are_named(params, message):
    with pytest.raises(ParameterError, match=message):
        IngestionConfig.from_params({**ROOT, **params})


def test_workers_auto_is_the_cpu_count():
    import os

    assert IngestionConfig.from_params({**ROOT, "workers": "auto"}).workers == (os.cpu_count() or 1)


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"radius_m": -5}, r"pairing.radius_m must be a number in \(0, inf\), got -5"),
        ({"n_features": 0}, r"pairing.n_features must be an integer >= 1, got 0"),
        ({"ratio": 1.2}, r"pairing.ratio must be a number in \(0, 1\], got 1.2"),
        ({"ransac_method": "lmeds"}, r"pairing.ransac_method must be one of"),
        ({"max_heading_diff_deg": 200}, r"pairing.max_heading_diff_deg must be a number in \[0, 180\]"),
        ({"descriptor_size": [128]}, r"pairing.descriptor_size must be \[width, height\]"),
    ],
)
def test_pairing_parameters_are_named(params, message):
    with pytest.raises(ParameterError, match=message):
        PairingConfig.from_params(params)


def test_ordered_map_refuses_zero_workers():
    with pytest.raises(ValueError, match="workers must be >= 1, got 0"):
        list(ordered_map(abs, [1, -2], workers=0))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"fractions": {"train": -1, "test": 1}},
            r"annotation.split.fractions.train must be a number in \[0",
        ),
        ({"fractions": {"trian": 0.6, "test": 0.4}}, r"annotation.split.fractions must be a mapping of"),
        ({"place_length_m": 0}, r"annotation.split.place_length_m must be a number in \(0, inf\), got 0"),
        ({"block_frames": 2.5}, r"annotation.split.block_frames must be an integer >= 1, got 2.5"),
    ],
)
def test_annotation_split_parameters_are_named(kwargs, message):
    import pandas as pd

    from night_pipeline.annotation.split import split_by_place

    with pytest.raises(ParameterError, match=message):
        split_by_place(pd.DataFrame(), **{"fractions": {"train": 0.7, "test": 0.3}, **kwargs})
