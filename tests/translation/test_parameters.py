from pathlib import Path

import pytest
from kedro.config import OmegaConfigLoader

from night_pipeline.settings import CONFIG_LOADER_ARGS
from night_pipeline.translation import TRANSLATORS, get_translator_class
from night_pipeline.translation.registry import configured_method

CONF = Path(__file__).resolve().parents[2] / "conf"


def load_parameters(env: str) -> dict:
    args = {k: v for k, v in CONFIG_LOADER_ARGS.items() if k != "default_run_env"}
    return OmegaConfigLoader(conf_source=str(CONF), env=env, **args)["parameters"]


@pytest.mark.parametrize("env", ["base", "quality", "paper", "test"])
def test_every_profile_names_valid_methods_and_parameters(env):
    params = load_parameters(env if env != "base" else "local")
    tr = params["translation"]
    for name in tr["enabled"]:
        method, method_params = configured_method(name, tr["methods"])
        # building validates keys and sizes (the U-Net size checks) without training
        get_translator_class(method)(method_params, device="cpu")
    if "patches" in params:
        assert tr["methods"]["patch_pix2pix"]["image_size"] == params["patches"]["patch_size"]


def test_the_base_profile_names_only_what_differs_from_each_methods_defaults():
    methods = load_parameters("local")["translation"]["methods"]
    for name, block in methods.items():
        defaults = TRANSLATORS[name].DEFAULTS
        repeated = {k for k, v in (block or {}).items() if defaults.get(k, object()) == v} - {"image_size"}
        assert not repeated, f"translation.methods.{name} repeats its defaults {sorted(repeated)}"
