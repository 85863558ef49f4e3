"""Neural networks of the project, one model per module.

Builders take every choice as an explicit argument and return a ready ``nn.Module``; nothing here reads
configuration.
"""

from night_pipeline.models.init import init_weights
from night_pipeline.models.patchgan_discriminator import PatchGANDiscriminator, patchgan_receptive_field
from night_pipeline.models.todaygan_discriminator import LuminanceGradientDiscriminator
from night_pipeline.models.todaygan_generator import DomainDecoder, DomainEncoder, TwoDomainGenerator
from night_pipeline.models.unet_generator import UnetGenerator, check_unet_input_size, unet_depth_for

__all__ = [
    "DomainDecoder",
    "DomainEncoder",
    "LuminanceGradientDiscriminator",
    "PatchGANDiscriminator",
    "TwoDomainGenerator",
    "UnetGenerator",
    "check_unet_input_size",
    "init_weights",
    "patchgan_receptive_field",
    "unet_depth_for",
]
