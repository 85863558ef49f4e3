from pathlib import Path

import pytest
from kedro.config import OmegaConfigLoader

from night_pipeline.settings import CONFIG_LOADER_ARGS
from night_pipeline.translation import TRANSLATORS, get_translator_class

CONF = Path(__file__).resolve().parents[2] / "conf"


def load_parameters(env: str) -> dict:
    args = {k: v for k, v in CONFIG_LOADER_ARGS.items() if k != "default_run_env"}
    return OmegaConfigLoader(conf_source=str(CONF), env=env, **args)["parameters"]


@pytest.mark.parametrize("env", ["base", "quality", "paper", "test"])
def test_every_profile_names_valid_methods_and_parameters(env):
    params = load_parameters(env if env != "base" else "local")
    tr = params["translation"]
    assert set(tr["enabled"]) <= set(TRANSLATORS)
    for name, method_params in tr["methods"].items():
        # building validates keys and sizes (the U-Net size checks) without training
        get_translator_class(name)(method_params, device="cpu")
    if "patches" in params:
        assert tr["methods"]["patch_pix2pix"]["image_size"] == params["patches"]["patch_size"]
