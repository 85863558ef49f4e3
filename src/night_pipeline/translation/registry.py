"""Names that parameters use for the night-to-day methods, and the classes behind them.

Adding a method is one module with a :class:`~night_pipeline.translation.base.Translator` subclass and one
entry here.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from night_pipeline.translation.base import META_FILE, Translator
from night_pipeline.translation.clahe import Clahe
from night_pipeline.translation.gamma_clahe import GammaClahe
from night_pipeline.translation.global_pix2pix import GlobalPix2Pix
from night_pipeline.translation.histogram_matching import HistogramMatching
from night_pipeline.translation.patch_pix2pix import PatchPix2Pix
from night_pipeline.translation.todaygan import ToDayGAN

TRANSLATORS: dict[str, type[Translator]] = {
    cls.name: cls for cls in (PatchPix2Pix, GlobalPix2Pix, ToDayGAN, HistogramMatching, Clahe, GammaClahe)
}


def get_translator_class(name: str) -> type[Translator]:
    try:
        return TRANSLATORS[name]
    except KeyError:
        raise ValueError(f"Unknown translation method {name!r}; known: {sorted(TRANSLATORS)}") from None


def configured_method(name: str, methods: Mapping[str, Any]) -> tuple[str, dict]:
    """The registry method and parameters a configured name runs. A block with a ``method`` key
    is a named variant of that method: its own keys over the method's configured block
    (``pix2pix_jitter: {method: patch_pix2pix, load_size: 142}`` is ``patch_pix2pix`` as
    configured, resized and cropped), so a study's variants run side by side in one pipeline."""
    block = dict(methods.get(name) or {})
    method = block.pop("method", name)
    if method != name:
        get_translator_class(method)  # names the unknown method
        block = {**dict(methods.get(method) or {}), **block}
    return method, block


def build_translator(
    name: str, params: Mapping[str, Any] | None = None, device: str | None = "auto", seed: int = 0
) -> Translator:
    """A new, unfitted translator of method ``name`` with its parameter dict."""
    return get_translator_class(name)(params, device=device, seed=seed)


def load_translator(path: str | Path, device: str | None = "auto") -> Translator:
    """Read a translator saved with ``Translator.save(path)``, whatever its method."""
    meta_path = Path(path) / META_FILE
    if not meta_path.is_file():
        raise FileNotFoundError(f"{meta_path} not found: not a saved translator directory")
    return get_translator_class(json.loads(meta_path.read_text())["method"]).load(path, device=device)
