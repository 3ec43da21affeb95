"""What one pre-training step reads: a reproducible image order and flipped training pairs."""

from __future__ import annotations

from typing import Any

import torch


class EpochOrder:
    """The image order of pre-training: each epoch a permutation of 0..n-1 seeded by (seed, epoch).

    Steps read consecutive slices of the concatenated epochs, so any step's batch is known
    without replaying the ones before it (what resuming needs).
    """

    def __init__(self, num_images: int, seed: int) -> None:
        self.num_images = int(num_images)
        self.seed = int(seed)
        self._cache: dict[int, list[int]] = {}

    def _epoch(self, epoch: int) -> list[int]:
        if epoch not in self._cache:
            if len(self._cache) > 4:
                self._cache.clear()
            generator = torch.Generator().manual_seed(self.seed * 104_729 + epoch)
            self._cache[epoch] = torch.randperm(self.num_images, generator=generator).tolist()
        return self._cache[epoch]

    def batch(self, step: int, batch_size: int) -> list[int]:
        """Dataset indices of 0-based `step` with `batch_size` images per step."""
        positions = range(step * batch_size, (step + 1) * batch_size)
        return [self._epoch(p // self.num_images)[p % self.num_images] for p in positions]


def training_pair(sample: Any, flip: bool, device: torch.device) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """(image, target) for torchvision's Mask R-CNN from a `fastsegm.data.Sample`, optionally
    flipped left-right (image, masks and boxes `[x1, y1, x2, y2]` -> `[W - x2, y1, W - x1, y2]`).

    Raises ValueError naming the sample when it is not a Sample or has a box of zero width or
    height (torchvision rejects those mid-training).
    """
    if not hasattr(sample, "to_torchvision"):
        raise ValueError(f"pretrain: dataset items must be fastsegm.data.Sample, got {type(sample).__name__}")
    image, target = sample.to_torchvision()
    boxes = target["boxes"]
    if boxes.numel() and not bool(((boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1])).all()):
        raise ValueError(f"{getattr(sample, 'source', '?')}: a box has zero width or height: {boxes.tolist()}")
    if flip:
        width = image.shape[-1]
        image = image.flip(-1)
        target["masks"] = target["masks"].flip(-1)
        target["boxes"] = torch.stack([width - boxes[:, 2], boxes[:, 1], width - boxes[:, 0], boxes[:, 3]], dim=1)
    target = {k: (v.to(device) if isinstance(v, torch.Tensor) else v) for k, v in target.items()}
    return image.to(device), target
