"""Helpers of the model tests: seeded synthetic shape images as fastsegm Samples, micro options.

A module of its own (not conftest.py) so that tests import it by a unique name.
"""

from __future__ import annotations

import numpy as np
import torch

from fastsegm.data import Sample

#: class id -> (RGB colour, shape): what a detector has to tell apart.
SHAPE_CLASSES = {1: ((220, 40, 40), "rectangle"), 2: ((40, 200, 60), "ellipse"), 3: ((50, 80, 230), "rectangle")}

#: tiny_c4 options that make a micro network (seconds per hundred steps on one core).
MICRO_OPTIONS = {"width": 32, "head_width": 64, "bottleneck": 16, "mask_width": 16,
                 "min_size": 64, "max_size": 96, "rpn_post_nms_top_n_train": 100,
                 "box_batch_size_per_image": 32}


def shape_sample(rng: np.random.Generator, index: int, height: int = 64, width: int = 96,
                 max_objects: int = 3) -> Sample:
    """Noise background with 1..max_objects coloured rectangles / ellipses (tight boxes, full masks)."""
    image = rng.integers(0, 90, size=(height, width, 3), dtype=np.uint8)
    masks, labels = [], []
    rows, cols = np.mgrid[:height, :width]
    for _ in range(int(rng.integers(1, max_objects + 1))):
        label = int(rng.integers(1, len(SHAPE_CLASSES) + 1))
        colour, shape = SHAPE_CLASSES[label]
        h, w = int(rng.integers(14, 36)), int(rng.integers(14, 36))
        y, x = int(rng.integers(0, height - h)), int(rng.integers(0, width - w))
        if shape == "rectangle":
            mask = (rows >= y) & (rows < y + h) & (cols >= x) & (cols < x + w)
        else:
            mask = ((rows - y - h / 2) / (h / 2)) ** 2 + ((cols - x - w / 2) / (w / 2)) ** 2 <= 1
        for previous in masks:  # later objects occlude earlier ones
            previous &= ~mask
        image[mask] = colour
        masks.append(mask)
        labels.append(label)
    keep = [i for i, m in enumerate(masks) if m.sum() > 20]
    masks_array = np.stack([masks[i] for i in keep]).astype(np.uint8)
    from fastsegm.data import boxes_from_masks

    return Sample(image=image, boxes=boxes_from_masks(masks_array),
                  labels=np.array([labels[i] for i in keep], dtype=np.int64), masks=masks_array,
                  image_id=index + 1, file_name=f"shape_{index:04d}.png", source=f"<shapes {index}>")


class ShapesDataset(torch.utils.data.Dataset):
    """`n` seeded shape images (as fastsegm.data.Sample), built once."""

    def __init__(self, n: int, seed: int = 0, **kwargs) -> None:
        rng = np.random.default_rng(seed)
        self.samples = [shape_sample(rng, i, **kwargs) for i in range(n)]

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, index: int) -> Sample:
        return self.samples[index]
