"""Project settings. See https://docs.kedro.org/en/stable/kedro_project_setup/settings.html."""

from kedro.config import OmegaConfigLoader

from night_pipeline.hooks import RunTimingsHooks

# run_timings.csv per run; tells the incremental runner where data_root is (docs/platform.md)
HOOKS = (RunTimingsHooks(),)

CONFIG_LOADER_CLASS = OmegaConfigLoader
CONFIG_LOADER_ARGS = {
    "base_env": "base",
    "default_run_env": "local",
    # profiles (quality, paper, test) override only the values they name
    "merge_strategy": {"parameters": "soft", "globals": "soft"},
}
