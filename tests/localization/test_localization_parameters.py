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
    r, frames = p["regressor"], p["frames"]
    assert set(r["backbones"]) <= set(BACKBONES)
    assert set(p["saliency"]["targets"]) <= set(TARGETS)
    assert r["input"]["crop"] <= r["input"]["resize_height"]
    assert r["train"]["batch_size"] >= 2 and not set(frames["train_traversals"]) & set(
        frames["test_traversals"]
    )


def test_paper_profile_has_the_study_values():
    p = _params("paper")
    r = p["regressor"]
    assert r["train"]["batch_size"] == 64 and r["input"]["crop"] == 224
    assert r["backbones"] == ["resnet152", "googlenet"]
    assert r["train"]["lr"] == 1e-4 and r["model"]["dropout"] == 0.12 and r["model"]["bn_momentum"] == 0.01
    assert p["saliency"]["n_steps"] == 40 and p["saliency"]["nt_samples"] == 35


def _param_value(params: dict, name: str):
    value = params
    for key in name.removeprefix("params:").split("."):
        value = value[key]
    return value


def test_a_saliency_setting_reaches_compute_saliency_only_and_no_training():
    """The nodes take narrow ``params:localization.<block>`` inputs, so the incremental runner
    (which compares each ``params:`` input's value) re-runs only the saliency node, and what
    reads its outputs, when a saliency setting changes; it fails for a node taking all of
    ``params:localization``."""
    from kedro.framework.project import configure_project

    from night_pipeline.pipeline_registry import register_pipelines

    configure_project("night_pipeline")
    args = {k: v for k, v in CONFIG_LOADER_ARGS.items() if k != "default_run_env"}
    before = OmegaConfigLoader(conf_source=str(CONF), env="test", **args)["parameters"]
    after = {
        **before,
        "localization": {
            **before["localization"],
            "saliency": {**before["localization"]["saliency"], "n_steps": 7},
        },
    }
    default = register_pipelines()["__default__"]
    changed = {
        n.name
        for n in default.nodes
        for i in n.inputs
        if i.startswith("params:") and _param_value(before, i) != _param_value(after, i)
    }
    assert changed == {"compute_saliency"}
    downstream = {n.name for n in default.from_nodes("compute_saliency").nodes}
    assert downstream == {"compute_saliency", "build_report"}
    assert not any(n.startswith("train_") for n in downstream)
