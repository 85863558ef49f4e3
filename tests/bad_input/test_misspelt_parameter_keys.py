"""A parameter key that conf/base does not have (``--params pairing.radiuss_m=3``, or a misspelt key
in a YAML file of another environment) fails the run before any node runs, naming the key, the
nearest valid key and where it came from (both used to pass silently, and the default was used).
Every profile the project ships passes the check."""

import shutil
from pathlib import Path

import pytest
from kedro.config import OmegaConfigLoader
from kedro.framework.session import KedroSession
from kedro.framework.startup import bootstrap_project

from night_pipeline.checks import ParameterError
from night_pipeline.parameter_keys import (
    FREE_FORM,
    TEMPLATES,
    base_parameters,
    check_parameter_keys,
    unknown_keys,
)
from night_pipeline.settings import CONFIG_LOADER_ARGS

PROJECT = Path(__file__).resolve().parents[2]
PROFILES = ("base", "test", "quality", "paper", "cambridge")


def _loader(env: str, conf: Path = PROJECT / "conf", runtime_params: dict | None = None) -> OmegaConfigLoader:
    args = {k: v for k, v in CONFIG_LOADER_ARGS.items() if k != "default_run_env"}
    return OmegaConfigLoader(conf_source=str(conf), env=env, runtime_params=runtime_params, **args)


def _run(tmp_path, monkeypatch, runtime_params=None):
    """``kedro run --env test --pipelines ingestion`` on a copy of conf/ (and a temporary working
    folder, so nothing is written into the project whatever happens)."""
    bootstrap_project(PROJECT)
    monkeypatch.chdir(tmp_path)
    with KedroSession.create(project_path=PROJECT, env="test", conf_source=str(tmp_path / "conf"),
                             runtime_params=runtime_params) as session:
        session.run(pipeline_names=["ingestion"])


@pytest.fixture
def conf(tmp_path) -> Path:
    shutil.copytree(PROJECT / "conf", tmp_path / "conf", ignore=shutil.ignore_patterns("local"))
    (tmp_path / "conf" / "local").mkdir()
    return tmp_path / "conf"


def test_a_misspelt_params_key_fails_the_run_naming_it_and_the_nearest_key(tmp_path, monkeypatch, conf):
    with pytest.raises(ParameterError) as err:
        _run(tmp_path, monkeypatch, runtime_params={"pairing": {"radiuss_m": 3}})
    assert "pairing.radiuss_m (did you mean pairing.radius_m?), from --params" in str(err.value)


def test_a_misspelt_yaml_key_fails_the_run_naming_it_and_the_nearest_key(tmp_path, monkeypatch, conf):
    (conf / "test" / "parameters_mine.yml").write_text("ingestion:\n  max_bad_fracton: 0.1\n"
                                                       "annotation:\n  split:\n    plcae_length_m: 5\n")
    with pytest.raises(ParameterError) as err:
        _run(tmp_path, monkeypatch)
    assert str(err.value).splitlines()[1:] == [
        "  annotation.split.plcae_length_m (did you mean annotation.split.place_length_m?), "
        "from a parameters file of conf/test",
        "  ingestion.max_bad_fracton (did you mean ingestion.max_bad_fraction?), "
        "from a parameters file of conf/test",
    ]


@pytest.mark.parametrize("env", PROFILES)
def test_every_profile_passes_the_check(env):
    loader = _loader(env)
    check_parameter_keys(loader["parameters"], base_parameters(loader), env=env)


def test_free_form_blocks_take_any_name_and_overriding_blocks_are_checked_as_their_template():
    reference = base_parameters(_loader("base"))
    given = {
        "annotation": {"class_map": {"aliases": {"Verkehrszeichen": "traffic_sign"}}},
        "segmentation": {"models": {"semantic": {"name": "semantic", "train": {"anything": 1}}}},
        "translation": {"methods": {"pix2pix_jitter": {"method": "patch_pix2pix", "load_size": 142}}},
        "protocols": {"known_map": {"translation": {"enabled": [], "seeed": 1,
                                                    "methods": {"clahe": {"clip_limit": 3}}}}},
        "annotation_": {},
    }
    assert unknown_keys(given, reference) == [
        ("protocols.known_map.translation.seeed", "protocols.known_map.translation.seed"),
        ("annotation_", "annotation"),
    ]


def test_every_free_form_block_and_template_is_a_block_of_conf_base():
    """A renamed block must not leave its entry behind (it would free-form nothing)."""
    reference = base_parameters(_loader("base"))
    for path in [*FREE_FORM, *TEMPLATES.values(), *(p.replace("*", "known_map") for p in TEMPLATES)]:
        node = reference
        for part in path.split("."):
            node = node[part]
        assert isinstance(node, dict), path
