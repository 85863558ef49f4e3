"""Every profile's localization parameters resolve and name what the code supports."""

from pathlib import Path

import pytest
from kedro.config import OmegaConfigLoader

from night_pipeline.localization.regressor import BACKBONES
from night_pipeline.localization.saliency import TARGETS
from night_pipeline.settings import CONFIG_LOADER_ARGS

CONF = Path(__file__).resolve().parents[2] / "conf"


def _params(env: str) -> dict:
    args = {k: v for k, v in CONFIG_LOADER_ARGS.items() if k != "default_run_env"}
    return OmegaConfigLoader(conf_source=str(CONF), env=env, **args)["parameters"]["localization"]


@pytest.mark.parametrize("env", ["test", "quality", "paper", "local"])
def test_profiles(env):
    p = _params(env)
    assert set(p["backbones"]) <= set(BACKBONES)
    assert set(p["saliency"]["targets"]) <= set(TARGETS)
    assert p["input"]["crop"] <= p["input"]["resize_height"]
    assert p["train"]["batch_size"] >= 2 and not set(p["train_traversals"]) & set(p["test_traversals"])


def test_paper_profile_has_the_study_values():
    p = _params("paper")
    assert p["train"]["batch_size"] == 64 and p["input"]["crop"] == 224
    assert p["backbones"] == ["resnet152", "googlenet"]
    assert p["train"]["lr"] == 1e-4 and p["model"]["dropout"] == 0.12 and p["model"]["bn_momentum"] == 0.01
    assert p["saliency"]["n_steps"] == 40 and p["saliency"]["nt_samples"] == 35
