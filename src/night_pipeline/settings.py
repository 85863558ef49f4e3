"""Project settings. See https://docs.kedro.org/en/stable/kedro_project_setup/settings.html."""

import warnings

from kedro.config import OmegaConfigLoader

from night_pipeline.hooks import RunGuardHooks, RunTimingsHooks
from night_pipeline.parameter_keys import ParameterKeysHook

# run_timings.csv per run; tells the incremental runner where data_root is (docs/platform.md);
# RunGuardHooks: one run at a time per data folder, atomic saves, temporary folders under it
HOOKS = (RunTimingsHooks(), RunGuardHooks())
# a parameter key that is not in conf/base's parameters fails the run before any node runs
HOOKS = (*HOOKS, ParameterKeysHook())

# Kedro's own config loader registers its resolvers through an OmegaConf call OmegaConf now
# deprecates: a warning box at every `kedro run` that no user of this project can act on
warnings.filterwarnings("ignore", message=r"register_new_resolver\(\) is deprecated", category=UserWarning,
                        module=r"kedro\.config\.omegaconf_config")

# The nodes that stack every protocol's table read namespaced outputs (known_map.matching_table) from
# outside their namespace on purpose; Kedro warns about every such dotted name
warnings.filterwarnings("ignore", message="One or more dataset names contain '.'", category=UserWarning)

CONFIG_LOADER_CLASS = OmegaConfigLoader
CONFIG_LOADER_ARGS = {
    "base_env": "base",
    "default_run_env": "local",
    # profiles (quality, paper, test) override only the values they name
    "merge_strategy": {"parameters": "soft", "globals": "soft"},
}
