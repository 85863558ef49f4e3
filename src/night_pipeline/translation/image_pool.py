"""History of generated images (Shrivastava et al. 2017), as in CycleGAN / ToDayGAN.

The discriminator is shown fakes drawn from a pool of the last ``size`` generated images: while the pool is
filling every new image is stored and returned; once full, each new image is, with probability 1/2, swapped
for a random stored one (which is returned and replaced by the new image), otherwise returned itself.
Randomness comes from the pool's own ``torch.Generator``, whose state travels with :meth:`state_dict`.
"""

from __future__ import annotations

import torch


class ImagePool:
    def __init__(self, size: int = 50, seed: int = 0) -> None:
        self.size = int(size)
        self.images: list[torch.Tensor] = []
        self.generator = torch.Generator().manual_seed(seed)

    def query(self, images: torch.Tensor) -> torch.Tensor:
        """Return a batch of the same shape mixing new and stored images (detached)."""
        if self.size <= 0:
            return images.detach()
        out = []
        for new in images.detach():
            image = new.unsqueeze(0).clone()
            if len(self.images) < self.size:
                self.images.append(image)
                out.append(image)
            elif torch.rand(1, generator=self.generator).item() > 0.5:
                idx = int(torch.randint(0, self.size, (1,), generator=self.generator).item())
                out.append(self.images[idx].clone())
                self.images[idx] = image
            else:
                out.append(image)
        return torch.cat(out, 0)

    def state_dict(self) -> dict:
        return {
            "size": self.size,
            "images": [t.cpu() for t in self.images],
            "rng": self.generator.get_state(),
        }

    def load_state_dict(self, state: dict, device: torch.device | str = "cpu") -> None:
        self.size = state["size"]
        self.images = [t.to(device) for t in state["images"]]
        self.generator.set_state(state["rng"])
