"""Night-to-day translation methods behind one interface (fit / convert / save / load) and a registry.

Methods: ``patch_pix2pix`` (the thesis's patch-level pix2pix), ``global_pix2pix`` (pix2pix on whole frames),
``todaygan`` (unpaired ToDayGAN-style), ``histogram_matching``, ``clahe`` and ``gamma_clahe``. This package
never
imports Kedro.
"""

from night_pipeline.translation.base import Translator, resolve_device
from night_pipeline.translation.clahe import Clahe
from night_pipeline.translation.gamma_clahe import GammaClahe
from night_pipeline.translation.global_pix2pix import GlobalPix2Pix, warp_day_onto_night
from night_pipeline.translation.histogram_matching import HistogramMatching
from night_pipeline.translation.patch_pix2pix import PatchPix2Pix
from night_pipeline.translation.registry import (
    TRANSLATORS,
    build_translator,
    get_translator_class,
    load_translator,
)
from night_pipeline.translation.todaygan import ToDayGAN

__all__ = [
    "TRANSLATORS",
    "Clahe",
    "GammaClahe",
    "GlobalPix2Pix",
    "HistogramMatching",
    "PatchPix2Pix",
    "ToDayGAN",
    "Translator",
    "build_translator",
    "get_translator_class",
    "load_translator",
    "resolve_device",
    "warp_day_onto_night",
]
