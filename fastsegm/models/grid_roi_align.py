"""RoIAlign as two small matrix products, a drop-in for torchvision's single-level `MultiScaleRoIAlign`.

Why: on a CPU, torchvision's `roi_align` backward runs about ten times slower than its forward and
took over 40 % of a tiny_c4 training step on 2 cores. With one sample per bin (sampling_ratio=1)
RoIAlign is bilinear interpolation at the bin centres of an axis-aligned box, which separates into
a (bins x W) weight matrix along x and a (bins x H) one along y: pooling a box is
`W_y @ F @ W_x^T` per channel, and its backward is matrix products too (no scatter). That is
1.5-1.9x faster forward + backward than the `grid_sample` formulation this module used before
(512 boxes of 128 channels on a 20x15 map, 2 threads) and 4-5x faster than torchvision's. For boxes
inside the feature map the values equal `torchvision.ops.roi_align(..., sampling_ratio=1,
aligned=False)` (tested): Mask R-CNN only pools proposals clipped to the image and GT boxes, so the
two are interchangeable there. Outside the map torchvision returns zeros beyond one pixel, this
returns the border value (coordinates are clamped to the map).
"""

from __future__ import annotations

from typing import Callable

import torch
import torch.nn.functional as F
from torch import nn


def _axis_weights(coords: torch.Tensor, size: int) -> torch.Tensor:
    """Bilinear weights (R, S, size) of sample coordinates `coords` (R, S) in feature pixels along
    an axis of `size` pixels; coordinates beyond the first / last pixel centre take its value."""
    coords = coords.clamp(0, size - 1)
    if size == 1:
        return torch.ones(*coords.shape, 1, dtype=coords.dtype, device=coords.device)
    low = coords.floor().clamp(max=size - 2)  # the last centre interpolates from size-2 with weight 0
    frac = (coords - low)[..., None]
    low = low.long()[..., None]
    weights = coords.new_zeros(*coords.shape, size)
    weights.scatter_(-1, low, 1 - frac)
    return weights.scatter_add_(-1, low + 1, frac)


def _pool_boxes(features: torch.Tensor, boxes: list[torch.Tensor], output_size: int, spatial_scale: float,
                pool_image: Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]) -> torch.Tensor:
    """What both forms share: the bin centres of each box in feature pixels, `pool_image(map
    (C, H, W), xs (R, S), ys (R, S)) -> (R, C, S, S)` per image, concatenated."""
    if len(boxes) != features.shape[0]:
        raise ValueError(f"{len(boxes)} box lists for a batch of {features.shape[0]} feature maps")
    channels = features.shape[1]
    # Bin centres as fractions of the box; torchvision (aligned=False) puts feature pixel j at j.
    centres = (torch.arange(output_size, dtype=features.dtype, device=features.device) + 0.5) / output_size
    pooled = []
    for image_index, image_boxes in enumerate(boxes):
        if image_boxes.shape[0] == 0:
            pooled.append(features.new_zeros((0, channels, output_size, output_size)))
            continue
        x1, y1, x2, y2 = (image_boxes.to(features.dtype) * spatial_scale).unbind(1)
        box_w = (x2 - x1).clamp(min=1.0)  # torchvision's minimum RoI size of one feature pixel
        box_h = (y2 - y1).clamp(min=1.0)
        xs = x1[:, None] + centres[None, :] * box_w[:, None]
        ys = y1[:, None] + centres[None, :] * box_h[:, None]
        pooled.append(pool_image(features[image_index], xs, ys))
    return torch.cat(pooled, dim=0)


def _interpolate_by_matrices(feature_map: torch.Tensor, xs: torch.Tensor, ys: torch.Tensor) -> torch.Tensor:
    along_x = _axis_weights(xs, feature_map.shape[2])  # (R, S, W)
    along_y = _axis_weights(ys, feature_map.shape[1])  # (R, S, H)
    # x first: the narrower axis (H = 15 against W = 20 for tiny_c4) is left for the second,
    # per-box product.
    rows = torch.einsum("chw,rtw->rcht", feature_map, along_x)
    return torch.einsum("rsh,rcht->rcst", along_y, rows)


def _interpolate_by_grid_sample(feature_map: torch.Tensor, xs: torch.Tensor, ys: torch.Tensor) -> torch.Tensor:
    channels, height, width = feature_map.shape
    n, size = xs.shape
    # align_corners=True maps -1 / +1 to the centres of the first / last feature pixel.
    gx = xs * (2.0 / max(width - 1, 1)) - 1.0
    gy = ys * (2.0 / max(height - 1, 1)) - 1.0
    grid = torch.stack([gx[:, None, :].expand(n, size, size), gy[:, :, None].expand(n, size, size)], dim=-1)
    sampled = F.grid_sample(feature_map[None], grid.reshape(1, n * size, size, 2),
                            mode="bilinear", padding_mode="border", align_corners=True)
    return sampled.reshape(channels, n, size, size).transpose(0, 1)


def grid_roi_align(features: torch.Tensor, boxes: list[torch.Tensor], output_size: int,
                   spatial_scale: float) -> torch.Tensor:
    """Pool each box of each image to output_size x output_size bins.

    features: (B, C, H, W). boxes: B tensors (R_b, 4) `[x1, y1, x2, y2]` in input-image pixels.
    spatial_scale: feature-map pixels per input pixel (1 / stride).
    Returns (sum R_b, C, output_size, output_size), the boxes of image 0 first.
    """
    return _pool_boxes(features, boxes, output_size, spatial_scale, _interpolate_by_matrices)


def sampled_roi_align(features: torch.Tensor, boxes: list[torch.Tensor], output_size: int,
                      spatial_scale: float) -> torch.Tensor:
    """`grid_roi_align` written with `grid_sample` (border padding): the slower, obvious form of
    the same bilinear samples, boxes beyond the map included. The reference that tests and
    benchmarks/bench_pretrain_step.py check the interpolation matrices against."""
    return _pool_boxes(features, boxes, output_size, spatial_scale, _interpolate_by_grid_sample)


class GridRoIAlign(nn.Module):
    """Single-level RoIAlign with `MultiScaleRoIAlign`'s call signature (`roi_heads` calls it so).

    featmap_name: key of the backbone's feature dict. output_size: bins per side.
    stride: input pixels per feature pixel (the backbone's total stride).
    """

    def __init__(self, featmap_name: str, output_size: int, stride: int) -> None:
        super().__init__()
        self.featmap_name = featmap_name
        self.output_size = int(output_size)
        self.stride = int(stride)

    def forward(self, x: dict[str, torch.Tensor], boxes: list[torch.Tensor],
                image_shapes: list[tuple[int, int]]) -> torch.Tensor:
        """x: features by name; boxes: per image (R_b, 4) xyxy; image_shapes: unused (kept for the
        `MultiScaleRoIAlign` interface; the scale is the fixed stride). Returns (R, C, S, S)."""
        return grid_roi_align(x[self.featmap_name], boxes, self.output_size, 1.0 / self.stride)

    def extra_repr(self) -> str:
        return f"featmap_name={self.featmap_name!r}, output_size={self.output_size}, stride={self.stride}"
