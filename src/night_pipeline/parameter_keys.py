"""Every parameter key a run is given must be one of conf/base's: a misspelt key (``--params
pairing.radiuss_m=3``, or ``radiuss_m:`` in a YAML file of another environment) is an error naming
the key and the nearest valid key, before any node runs (it used to pass, and the default was used).

conf/base's parameters are the reference: every key the code reads is there with its default.
A few blocks are free-form on purpose, listed in :data:`FREE_FORM` with the reason, and a block
that overrides another (a protocol's ``translation``) is checked against that other block
(:data:`TEMPLATES`). ``ParameterKeysHook`` runs the check when Kedro creates the context.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from fnmatch import fnmatchcase
from typing import Any

from kedro.config import OmegaConfigLoader
from kedro.framework.hooks import hook_impl

from night_pipeline.checks import ParameterError

# blocks whose keys are names the user chooses (dotted paths in conf/base; ``*``: any name)
FREE_FORM = {
    # a labelling tool's class names: ClassMap refuses an alias of a class it does not know
    "annotation.class_map.aliases": "alias -> canonical class",
    # named method configurations (a block with `method` is a variant); each block's keys are its
    # method's DEFAULTS, which checks.with_defaults enforces when the method is built, and conf/base
    # names only the values it changes (conf/test sets num_threads, conf/paper load_size)
    "translation.methods": "method or variant name -> that method's settings",
    # named model configurations (conf/paper adds `semantic` and `dynamic`); their model and
    # inference keys are enforced by checks.with_defaults and their train keys by TrainConfig
    "segmentation.models": "model name -> its configuration",
    "localization.regressor.checkpoints": "backbone -> local weights file",
    "map_localization.run.queries.baselines": "baseline name -> feature configuration",
    "map_localization.run.queries.composites": "composite name -> {frame, patches}",
    # fields of night_pipeline.synthetic.render.Lighting, which refuses others by name
    "synthetic.lighting": "Lighting field -> value",
}
# blocks that override another block: checked against that block's keys
TEMPLATES = {"protocols.*.translation": "translation"}


def _reference_at(reference: Mapping[str, Any], path: str) -> Any:
    node: Any = reference
    for part in path.split("."):
        node = node.get(part) if isinstance(node, Mapping) else None
    return node


def unknown_keys(params: Mapping[str, Any], reference: Mapping[str, Any]) -> list[tuple[str, str]]:
    """``(key, nearest valid key)`` of every dotted key of ``params`` that ``reference`` (conf/base's
    parameters) lacks. Below a key whose reference value is not a mapping (a leaf, a list, null)
    anything goes, as it does inside the blocks of :data:`FREE_FORM`."""
    found: list[tuple[str, str]] = []

    def walk(given: Mapping[str, Any], ref: Mapping[str, Any], ref_path: str, path: str) -> None:
        for key, value in given.items():
            ref_key = f"{ref_path}.{key}" if ref_path else str(key)
            dotted = f"{path}.{key}" if path else str(key)
            template = next((t for p, t in TEMPLATES.items() if fnmatchcase(ref_key, p)), None)
            if template is not None:
                ref_key, child = template, _reference_at(reference, template)
            elif key in ref:
                child = ref[key]
            else:
                nearest = difflib.get_close_matches(str(key), [str(k) for k in ref], n=1, cutoff=0.0)
                found.append((dotted, f"{path}.{nearest[0]}" if path and nearest else
                              (nearest[0] if nearest else "")))
                continue
            if ref_key in FREE_FORM or not (isinstance(value, Mapping) and isinstance(child, Mapping)):
                continue
            walk(value, child, ref_key, dotted)

    walk(params, reference, "", "")
    return found


def check_parameter_keys(params: Mapping[str, Any], reference: Mapping[str, Any],
                         runtime_params: Mapping[str, Any] | None = None, env: str = "") -> None:
    """Raise :class:`ParameterError` naming every key of ``params`` that conf/base's ``reference``
    lacks, with the nearest valid key and where it came from (``--params`` or a YAML file)."""
    unknown = unknown_keys(params, reference)
    if not unknown:
        return
    given = {key for key, _ in unknown_keys(runtime_params or {}, reference)}
    where = f"a parameters file of conf/{env}" if env else "a parameters file"
    lines = [f"  {key} (did you mean {nearest}?), from {'--params' if key in given else where}"
             for key, nearest in sorted(unknown)]
    raise ParameterError("unknown parameter key(s), not in conf/base's parameters:\n" + "\n".join(lines))


def base_parameters(loader: OmegaConfigLoader) -> dict[str, Any]:
    """conf/base's parameters alone, read as ``loader`` reads its environments."""
    base = loader.base_env or "base"
    try:
        return OmegaConfigLoader(conf_source=loader.conf_source, env=base, base_env=base,
                                 default_run_env=base, config_patterns=loader.config_patterns,
                                 merge_strategy=loader.merge_strategy)["parameters"]
    finally:
        # a new loader registers its own ``globals`` resolver for the whole process: give the run's
        # back, or its catalog resolves ${globals:data_root} from conf/base (conf/test wrote to data/)
        loader._register_globals_resolver()


class ParameterKeysHook:
    """Checks the run's parameters (profiles and ``--params`` merged) against conf/base's keys as
    soon as Kedro creates the context, before any node runs."""

    @hook_impl
    def after_context_created(self, context) -> None:
        loader = context.config_loader
        check_parameter_keys(loader["parameters"], base_parameters(loader),
                             getattr(loader, "runtime_params", None), env=context.env or "")
