"""pix2pix on whole aligned night/day frames (the thesis's "global" comparison).

The same networks, losses and training as :mod:`~night_pipeline.translation.patch_pix2pix`, on whole frames
brought to ``frame_size`` = [width, height] — a size the U-Net takes, checked when the translator is built,
before any training — by resizing (``fit_mode: resize``) or by reflection padding at the right and bottom
(``fit_mode: pad``; frames larger than ``frame_size`` are an error naming both sizes). :meth:`convert` undoes
it, so converted frames have the input frames' size and can be cut into the same test patches as the
patch-level method. The training pairs must be pixel-aligned: :func:`warp_day_onto_night` warps a day frame
onto its night frame with the pairing's homography.
"""

from __future__ import annotations

from typing import Any, ClassVar

import cv2
import numpy as np

from night_pipeline.models import unet_depth_for
from night_pipeline.translation.patch_pix2pix import PatchPix2Pix


def warp_day_onto_night(
    day: np.ndarray, homography: np.ndarray | list[float], night_shape: tuple[int, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """Warp a day frame into the night frame's pixel grid with ``homography`` (3x3, or 9 floats row-major,
    mapping DAY pixel coordinates onto NIGHT pixel coordinates, as in ``frame_pairs``).

    Returns the warped day frame and a boolean mask of night pixels that day pixels cover.
    """
    h_mat = np.asarray(homography, dtype=np.float64).reshape(3, 3)
    height, width = night_shape[:2]
    warped = cv2.warpPerspective(
        day, h_mat, (width, height), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT
    )
    valid = (
        cv2.warpPerspective(
            np.full(day.shape[:2], 255, np.uint8),
            h_mat,
            (width, height),
            flags=cv2.INTER_NEAREST,
            borderMode=cv2.BORDER_CONSTANT,
        )
        > 0
    )
    return warped, valid


class GlobalPix2Pix(PatchPix2Pix):
    name: ClassVar[str] = "global_pix2pix"
    fits_on: ClassVar[tuple[str, ...]] = ("frame_pairs",)
    DEFAULTS: ClassVar[dict[str, Any]] = {
        **{k: v for k, v in PatchPix2Pix.DEFAULTS.items() if k != "image_size"},
        "frame_size": [256, 256],  # [width, height] the frames are brought to; multiples of 2^depth
        "fit_mode": "resize",  # resize | pad
        "max_depth": 8,  # cap of the derived depth (the reference's unet_256)
        "inference_batch_size": 4,
    }

    def model_size(self) -> tuple[int, int]:
        width, height = (int(v) for v in self.params["frame_size"])
        return height, width

    def model_depth(self) -> int:
        if self.params["depth"] is not None:
            return int(self.params["depth"])
        h, w = self.model_size()
        return unet_depth_for(h, w, max_depth=self.params["max_depth"])

    def validate_params(self) -> None:
        if self.params["fit_mode"] not in ("resize", "pad"):
            raise ValueError(
                f"{self.name}: fit_mode must be 'resize' or 'pad', got {self.params['fit_mode']!r}"
            )
        super().validate_params()

    def _to_model(self, images: list[np.ndarray], what: str) -> list[np.ndarray]:
        h, w = self.model_size()
        out = []
        for i, img in enumerate(images):
            if self.params["fit_mode"] == "resize":
                res = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
            else:
                if img.shape[0] > h or img.shape[1] > w:
                    raise ValueError(
                        f"{self.name}: {what}[{i}] is {img.shape[0]}x{img.shape[1]} (height x width), "
                        f"larger than frame_size {h}x{w}; fit_mode 'pad' cannot shrink it "
                        f"(use fit_mode 'resize' or a larger frame_size)"
                    )
                res = cv2.copyMakeBorder(
                    img, 0, h - img.shape[0], 0, w - img.shape[1], cv2.BORDER_REFLECT_101
                )
            if img.ndim == 3 and res.ndim == 2:
                res = res[:, :, None]
            out.append(res)
        return out

    def _from_model(self, outputs: list[np.ndarray], originals: list[np.ndarray]) -> list[np.ndarray]:
        result = []
        for out, orig in zip(outputs, originals, strict=True):
            oh, ow = orig.shape[:2]
            if self.params["fit_mode"] == "resize":
                res = cv2.resize(out, (ow, oh), interpolation=cv2.INTER_LINEAR)
            else:
                res = out[:oh, :ow]
            if orig.ndim == 3 and res.ndim == 2:
                res = res[:, :, None]
            if orig.ndim == 2 and res.ndim == 3:
                res = res[:, :, 0]
            result.append(np.ascontiguousarray(res))
        return result
