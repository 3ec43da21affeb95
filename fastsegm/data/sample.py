"""The one sample type every reader returns, and the one box rule every reader uses."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np


def boxes_from_masks(masks: np.ndarray) -> np.ndarray:
    """Tight continuous boxes of instance masks.

    masks: (N, H, W), non-zero = object. Returns (N, 4) float32 `[x1, y1, x2, y2]` with
    x1 = min column, x2 = max column + 1 (docs/data_formats.md#readers), so a one-pixel mask has
    width 1.
    Raises ValueError for an empty mask (readers skip or reject those before calling this).
    """
    masks = np.asarray(masks)
    if masks.ndim != 3:
        raise ValueError(f"masks must be (N, H, W), got shape {masks.shape}")
    boxes = np.zeros((masks.shape[0], 4), dtype=np.float32)
    for i, mask in enumerate(masks):
        rows = np.flatnonzero(mask.any(axis=1))
        cols = np.flatnonzero(mask.any(axis=0))
        if rows.size == 0:
            raise ValueError(f"mask {i} is empty: it has no box")
        boxes[i] = (cols[0], rows[0], cols[-1] + 1, rows[-1] + 1)
    return boxes


@dataclasses.dataclass
class Sample:
    """One annotated image.

    image: (H, W, 3) uint8 RGB. boxes: (N, 4) float32 continuous `[x1, y1, x2, y2]` (the tight box
    of each mask). labels: (N,) int64 class ids of the dataset manifest (1-based; 0 is background).
    masks: (N, H, W) uint8 in {0, 1}. image_id: 1-based line number in the split file.
    file_name: that split line. source: path of the image file it was read from.
    """

    image: np.ndarray
    boxes: np.ndarray
    labels: np.ndarray
    masks: np.ndarray
    image_id: int
    file_name: str
    source: str

    def __post_init__(self) -> None:
        n = len(self.labels)
        h, w = self.image.shape[:2]
        if self.boxes.shape != (n, 4) or self.masks.shape != (n, h, w):
            raise ValueError(
                f"{self.source}: inconsistent sample: {n} labels, boxes {self.boxes.shape}, "
                f"masks {self.masks.shape}, image {self.image.shape}")

    @property
    def height(self) -> int:
        return int(self.image.shape[0])

    @property
    def width(self) -> int:
        return int(self.image.shape[1])

    def to_torchvision(self) -> tuple[Any, dict[str, Any]]:
        """(image, target) as torchvision's Mask R-CNN takes them.

        image: float32 (3, H, W) in [0, 1]; target: boxes float32 (N, 4), labels int64 (N,),
        masks uint8 (N, H, W), image_id int64 scalar.
        """
        import torch

        image = torch.from_numpy(np.ascontiguousarray(self.image)).permute(2, 0, 1).float().div_(255)
        target = {
            "boxes": torch.as_tensor(self.boxes, dtype=torch.float32).reshape(-1, 4),
            "labels": torch.as_tensor(self.labels, dtype=torch.int64),
            "masks": torch.as_tensor(self.masks, dtype=torch.uint8),
            "image_id": torch.tensor(self.image_id, dtype=torch.int64),
        }
        return image, target
