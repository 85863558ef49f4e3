"""Night-to-day translation methods behind one interface (fit / convert / save / load) and a registry.

Methods: ``patch_pix2pix`` (the thesis's patch-level pix2pix), ``global_pix2pix`` (pix2pix on whole frames),
``todaygan`` (unpaired ToDayGAN-style), ``histogram_matching``, ``clahe`` and ``gamma_clahe``. This package
never imports Kedro. Its names load on first use (PEP 562), so importing a light submodule
(``translation.compose``) does not import torch.
"""

from __future__ import annotations

import importlib

_HOMES = {
    "Translator": "base", "resolve_device": "base", "Clahe": "clahe", "GammaClahe": "gamma_clahe",
    "GlobalPix2Pix": "global_pix2pix", "warp_day_onto_night": "global_pix2pix",
    "HistogramMatching": "histogram_matching", "PatchPix2Pix": "patch_pix2pix", "ToDayGAN": "todaygan",
    "TRANSLATORS": "registry", "build_translator": "registry", "get_translator_class": "registry",
    "load_translator": "registry",
}

__all__ = [  # the names of _HOMES
    "TRANSLATORS", "Clahe", "GammaClahe", "GlobalPix2Pix", "HistogramMatching", "PatchPix2Pix", "ToDayGAN",
    "Translator", "build_translator", "get_translator_class", "load_translator", "resolve_device",
    "warp_day_onto_night",
]


def __getattr__(name: str):
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_HOMES[name]}"), name)
