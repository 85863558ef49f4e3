"""Evaluation protocols: which night frames a converter fits on, and which it is tested on.

Two questions need two protocols. *Unseen places* (the split by place of ``annotation.split``):
test signs and places the converter never saw — the harshest test. *Known map*: the day images of
the route exist before any night query and the converter was fitted on an earlier night drive of
the same route (ToDayGAN's setting, and the thesis's): every night frame of ``train_traversals``
trains, every night frame of ``test_traversals`` tests, places shared. Under either, no night
frame of the test side is ever used for fitting.

A protocol is a named block of ``protocols`` in the parameters; the pipelines that depend on it
(patches, translation, evaluation, the localizations of converted frames) run once per protocol
in the Kedro namespace of its name (:data:`PROTOCOLS`), and their tables are stacked with a
``protocol`` column. No Kedro here.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import pandas as pd

from night_pipeline import checks
from night_pipeline.stages import StageSkipped

# the namespaces the protocol-dependent pipelines are built in, in report order
PROTOCOLS = ("unseen_places", "known_map")
SPLITS = ("by_place", "by_traversal")
INSTANCE_SOURCES = ("pipeline", "ground_truth")
KEYS = {
    "name",
    "split",
    "train_traversals",
    "test_traversals",
    "instances",
    "test_patches_per_sign",
    "translation",
    "description",
}


@dataclass(frozen=True)
class Protocol:
    """One protocol's settings (``protocols.<name>``)."""

    name: str
    split: str = "by_place"
    train_traversals: tuple[str, ...] = ()
    test_traversals: tuple[str, ...] = ()
    instances: str = "pipeline"
    test_patches_per_sign: int | None = None
    translation: dict | None = None

    @classmethod
    def from_params(cls, params: dict) -> Protocol:
        """From a ``protocols.<name>`` block, which repeats its ``name`` (the namespace it runs in)."""
        if not isinstance(params.get("name"), str):
            raise checks.ParameterError(
                f"a protocols block needs its name (name: <namespace>), got {params!r}"
            )
        name = params["name"]
        where = f"protocols.{name}"
        unknown = sorted(set(params) - KEYS)
        if unknown:
            raise checks.ParameterError(f"{where}: unknown key(s) {unknown} (known: {sorted(KEYS)})")
        split = checks.one_of(f"{where}.split", params.get("split", "by_place"), SPLITS)
        train = tuple(params.get("train_traversals") or ())
        test = tuple(params.get("test_traversals") or ())
        if split == "by_traversal":
            if not train or not test:
                raise checks.ParameterError(
                    f"{where}: split by_traversal needs train_traversals and test_traversals"
                )
            if set(train) & set(test):
                raise checks.ParameterError(
                    f"{where}: {sorted(set(train) & set(test))} in both train_traversals and test_traversals"
                )
        elif train or test:
            raise checks.ParameterError(f"{where}: train/test_traversals belong to split by_traversal")
        per_sign = params.get("test_patches_per_sign")
        return cls(
            name=name,
            split=split,
            train_traversals=train,
            test_traversals=test,
            instances=checks.one_of(
                f"{where}.instances", params.get("instances", "pipeline"), INSTANCE_SOURCES
            ),
            test_patches_per_sign=None
            if per_sign is None
            else checks.integer(f"{where}.test_patches_per_sign", per_sign, 1),
            translation=dict(params.get("translation") or {}),
        )


def protocol_gate(name: str) -> str:
    """The stage plan's gate of protocol ``name``."""
    return f"protocol:{name}"


def cannot_run(protocol: Protocol, frame_index: pd.DataFrame) -> str | None:
    """Why the drive cannot run ``protocol`` (a night traversal it names is absent), or ``None``."""
    if protocol.split == "by_place":
        return None
    present = set(frame_index.loc[frame_index["condition"] == "night", "traversal"])
    missing = [t for t in (*protocol.train_traversals, *protocol.test_traversals) if t not in present]
    if not missing:
        return None
    return (
        f"night traversal(s) {missing} not in this drive (night traversals: {sorted(present) or 'none'}); "
        f"it needs one night drive to fit on and another to test on (protocols.{protocol.name})"
    )


def protocol_split(protocol: Protocol, frame_index: pd.DataFrame, data_split: pd.DataFrame) -> pd.DataFrame:
    """``data_split`` as this protocol assigns it (same columns; night frames it leaves unused get
    split ``unused``).

    ``by_place`` is ``data_split`` itself. ``by_traversal`` makes every night frame of a training
    traversal ``train`` and of a test traversal ``test``, whatever its place; day frames keep
    their split by place (the day control and the unpaired day frames stay as they are).

    Raises:
        StageSkipped: a named traversal is not in the frame index (the drive cannot run the protocol).
    """
    if protocol.split == "by_place":
        return data_split.copy()
    why_not = cannot_run(protocol, frame_index)
    if why_not:
        raise StageSkipped(protocol_gate(protocol.name), why_not)
    night = frame_index.loc[frame_index["condition"] == "night", ["frame_id", "traversal"]]
    role = night.set_index("frame_id")["traversal"].map(
        {
            **dict.fromkeys(protocol.train_traversals, "train"),
            **dict.fromkeys(protocol.test_traversals, "test"),
        }
    )
    out = data_split.copy()
    is_night = out["frame_id"].isin(role.index)
    out.loc[is_night, "split"] = out.loc[is_night, "frame_id"].map(role).fillna("unused").to_numpy()
    return out


def thin_test_patches(patches: pd.DataFrame, per_sign: int | None) -> pd.DataFrame:
    """At most ``per_sign`` test patches of each sign, evenly spread along its track (deterministic);
    training patches untouched. Keeps scoring's cost near that of the other protocol while every
    sign still counts for the intervals, which are resampled by sign."""
    if per_sign is None or patches is None:
        return patches
    test = patches["split"] == "test"
    keep = []
    for _, group in patches[test].sort_values("patch_id").groupby("object_id", sort=True):
        at = np.unique(np.linspace(0, len(group) - 1, min(per_sign, len(group))).round().astype(int))
        keep += group["patch_id"].iloc[at].tolist()
    return patches[~test | patches["patch_id"].isin(keep)].reset_index(drop=True)


def thin_patch_set(
    pairs: dict, index: pd.DataFrame, report: dict, protocol: Protocol
) -> tuple[dict, pd.DataFrame, dict]:
    """The patch pairs, index and report with the test patches :func:`thin_test_patches` keeps."""
    kept = thin_test_patches(index, protocol.test_patches_per_sign)
    report = {
        **report,
        "test_patches_per_sign": protocol.test_patches_per_sign,
        "test_pairs_kept": int((kept["split"] == "test").sum()),
    }
    return {pid: pairs[pid] for pid in kept["patch_id"]}, kept, report


def same_test_patches(pairs: dict, index: pd.DataFrame, patches: pd.DataFrame) -> tuple[dict, pd.DataFrame]:
    """Of patch pairs cut against another day drive, those of the protocol's test patches (same
    night window, same ``patch_id``): the second day target of exactly the patches scored."""
    test_ids = set(patches.loc[patches["split"] == "test", "patch_id"])
    kept = index[index["patch_id"].isin(test_ids)].reset_index(drop=True)
    return {pid: pairs[pid] for pid in kept["patch_id"]}, kept


def join_day_targets(
    table: pd.DataFrame, verdict: dict, control_table: pd.DataFrame | None, control_verdict: dict | None
) -> tuple[pd.DataFrame, dict]:
    """The matching table against the map's day drive and against the control day drive as one
    (``target``: ``map_day`` | ``control_day``), and the verdict with the control's beside it.

    Raises:
        StageSkipped: no patch was scored (a drive without labels cuts none).
    """
    if table is None or verdict is None:
        raise StageSkipped("patch matching", "no test patch was scored against the map's day drive")
    tables = [table.assign(target="map_day")]
    if control_table is not None:
        tables.append(control_table.assign(target="control_day"))
    joined = pd.concat(tables, ignore_index=True)
    joined = joined[["target", *[c for c in joined.columns if c != "target"]]]
    return joined, {**verdict, **({"control_day": control_verdict} if control_verdict is not None else {})}


def _merge(base: dict, override: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in override.items():
        out[key] = (
            _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
        )
    return out


def translation_settings(translation: dict, protocol: Protocol) -> dict:
    """``params:translation`` with the protocol's overrides merged in, and checkpoints in a folder of
    the protocol's own (one protocol never resumes another's model)."""
    out = _merge(translation, protocol.translation or {})
    out["checkpoint_dir"] = f"{str(translation['checkpoint_dir']).rstrip('/')}/{protocol.name}"
    return out


def night_settings(night: dict, protocol: Protocol) -> dict:
    """``localization.night`` for this protocol: a protocol by traversal tests its test traversals."""
    if protocol.split != "by_traversal":
        return night
    return {**night, "night_traversal": list(protocol.test_traversals)}


def stack(tables: dict[str, pd.DataFrame | None]) -> pd.DataFrame:
    """Per-protocol tables as one, ``protocol`` first (a protocol that did not run is absent).

    Raises:
        StageSkipped: no protocol made its table (the stage was left out under every protocol).
    """
    present = [
        t.assign(protocol=name)[["protocol", *t.columns]] for name, t in tables.items() if t is not None
    ]
    if not present:
        raise StageSkipped("protocols", f"no protocol made this table ({', '.join(tables)} all left out)")
    return pd.concat(present, ignore_index=True)


def collect(results: dict[str, dict | None]) -> dict:
    """``{protocol: result}`` of the protocols that ran (:func:`stack`'s twin for dicts)."""
    present = {name: r for name, r in results.items() if r is not None}
    if not present:
        raise StageSkipped("protocols", f"no protocol made this result ({', '.join(results)} all left out)")
    return present
