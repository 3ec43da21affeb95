"""Per-pixel samples for the On-line Segmentation (docs/method.md#sampling, F_s).

Only the GT boxes are RoIs. Each GT mask is cropped to its box and resized to the s x s grid of
F_s (bilinear, then >= 0.5); pixels inside the mask are positives of the instance's class, the
other pixels of the box its negatives. Per instance floor(r * count) positives and
floor(r * count) negatives are kept, r = 0.3, without replacement.
"""

from __future__ import annotations

import dataclasses
import math

import torch
import torch.nn.functional as F

from fastsegm.features.sampling import floor_fraction, sample_per_group


def mask_targets(masks: torch.Tensor, boxes: torch.Tensor, size: int) -> torch.Tensor:
    """GT masks on the s x s grid of their boxes.

    masks: (G, H, W) uint8/bool in {0, 1}; boxes: (G, 4) float `[x1, y1, x2, y2]` in the masks'
    pixel frame (the tight boxes of the masks, integer for every reader). The crop spans the
    pixels [floor(x1), ceil(x2)) x [floor(y1), ceil(y2)), clamped to the image, at least one
    pixel; bilinear resize with align_corners=False places output pixel i at
    x1 + (i + 0.5) * w / s, where RoIAlign samples bin i, so targets and F_s line up.
    Returns (G, size, size) bool.
    """
    count, height, width = masks.shape
    out = torch.zeros(count, size, size, dtype=torch.bool, device=masks.device)
    for g in range(count):  # a handful of instances per image: the loop is not over pixels
        x1 = min(max(int(math.floor(float(boxes[g, 0]))), 0), width - 1)
        y1 = min(max(int(math.floor(float(boxes[g, 1]))), 0), height - 1)
        x2 = max(min(int(math.ceil(float(boxes[g, 2]))), width), x1 + 1)
        y2 = max(min(int(math.ceil(float(boxes[g, 3]))), height), y1 + 1)
        crop = masks[g, y1:y2, x1:x2].to(torch.float32)[None, None]
        resized = F.interpolate(crop, size=(size, size), mode="bilinear", align_corners=False)
        out[g] = resized[0, 0] >= 0.5
    return out


@dataclasses.dataclass
class PixelSamples:
    """Sampled pixels of one image: instance (n,) int64 GT index, pixel (n,) int64 flat index
    y * s + x in the s x s grid, positive (n,) bool."""

    instance: torch.Tensor
    pixel: torch.Tensor
    positive: torch.Tensor

    def to(self, device: torch.device | str) -> "PixelSamples":
        return PixelSamples(self.instance.to(device), self.pixel.to(device), self.positive.to(device))


def sample_mask_pixels(targets: torch.Tensor, fraction: float, generator: torch.Generator) -> PixelSamples:
    """Keep floor(fraction * count) positive and negative pixels of every instance.

    targets: (G, s, s) bool from `mask_targets`. Sampling is uniform without replacement.
    """
    count = targets.shape[0]
    flat = targets.reshape(count, -1)
    pixels_per_instance = flat.shape[1]
    # Group 2g + 1 holds instance g's mask pixels, group 2g its background pixels.
    groups = (torch.arange(count, device=targets.device)[:, None] * 2 + flat.to(torch.int64)).reshape(-1)
    sizes = torch.bincount(groups, minlength=2 * count)
    chosen = sample_per_group(groups, floor_fraction(sizes, fraction), generator)
    return PixelSamples(chosen // pixels_per_instance, chosen % pixels_per_instance, groups[chosen] % 2 == 1)


def gather_pixel_features(features: torch.Tensor, samples: PixelSamples) -> torch.Tensor:
    """features: (G, C, s, s) F_s of the GT boxes -> (n, C) vectors of the sampled pixels."""
    count, channels = features.shape[:2]
    return features.reshape(count, channels, -1)[samples.instance, :, samples.pixel]
