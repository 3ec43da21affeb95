"""RoIAlign through `grid_sample`, a drop-in for torchvision's single-level `MultiScaleRoIAlign`.

Why: on a CPU, torchvision's `roi_align` backward runs about ten times slower than its forward and
took over 40 % of a tiny_c4 training step on 2 cores; `grid_sample`'s backward is vectorised. For
boxes inside the feature map the values equal `torchvision.ops.roi_align(..., sampling_ratio=1,
aligned=False)` (one bilinear sample at each bin centre; tested): Mask R-CNN only pools proposals
clipped to the image and GT boxes, so the two are interchangeable there. Outside the map
torchvision returns zeros beyond one pixel, this returns the border value.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def grid_roi_align(features: torch.Tensor, boxes: list[torch.Tensor], output_size: int,
                   spatial_scale: float) -> torch.Tensor:
    """Pool each box of each image to output_size x output_size bins.

    features: (B, C, H, W). boxes: B tensors (R_b, 4) `[x1, y1, x2, y2]` in input-image pixels.
    spatial_scale: feature-map pixels per input pixel (1 / stride).
    Returns (sum R_b, C, output_size, output_size), the boxes of image 0 first.
    """
    if len(boxes) != features.shape[0]:
        raise ValueError(f"{len(boxes)} box lists for a batch of {features.shape[0]} feature maps")
    channels, height, width = features.shape[1:]
    # Bin centres as fractions of the box; torchvision (aligned=False) puts feature pixel j at j.
    centres = (torch.arange(output_size, dtype=features.dtype, device=features.device) + 0.5) / output_size
    pooled = []
    for image_index, image_boxes in enumerate(boxes):
        n = image_boxes.shape[0]
        if n == 0:
            pooled.append(features.new_zeros((0, channels, output_size, output_size)))
            continue
        x1, y1, x2, y2 = (image_boxes.to(features.dtype) * spatial_scale).unbind(1)
        box_w = (x2 - x1).clamp(min=1.0)  # torchvision's minimum RoI size of one feature pixel
        box_h = (y2 - y1).clamp(min=1.0)
        xs = x1[:, None] + centres[None, :] * box_w[:, None]  # (R, S)
        ys = y1[:, None] + centres[None, :] * box_h[:, None]
        # align_corners=True maps -1 / +1 to the centres of the first / last feature pixel.
        gx = xs * (2.0 / max(width - 1, 1)) - 1.0
        gy = ys * (2.0 / max(height - 1, 1)) - 1.0
        grid = torch.stack([gx[:, None, :].expand(n, output_size, output_size),
                            gy[:, :, None].expand(n, output_size, output_size)], dim=-1)
        sampled = F.grid_sample(features[image_index:image_index + 1],
                                grid.reshape(1, n * output_size, output_size, 2),
                                mode="bilinear", padding_mode="border", align_corners=True)
        pooled.append(sampled.reshape(channels, n, output_size, output_size).transpose(0, 1))
    return torch.cat(pooled, dim=0)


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
