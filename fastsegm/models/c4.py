"""The C4 layout of Mask R-CNN from torchvision parts, shared by `tiny_c4` and `r50_c4`.

C4 (Detectron's name): one feature level (the end of res4, or the tiny backbone), an RPN with all
anchor types at that level, and a "res5" stage shared by the two RoI heads:
- box head: RoIAlign -> res5 -> global average pool (R-50-C4; or a fully connected layer,
  `FlattenedBoxHead`) -> F_d (R, C_d) -> `FastRCNNPredictor`;
- mask head: RoIAlign 14x14 -> res5 (7x7) -> `MaskRCNNPredictor` (2x2 deconvolution + ReLU = F_s,
  (R, C_s, 14, 14), then the per-class 1x1 logits).
Sharing res5 (one module instance used as `box_head.res5` and as `mask_head`) is what the paper's
R-50-C4 network does; forward hooks on `box_head` and `mask_predictor.relu` see each head's pass
only, while a hook on res5 itself would fire for both.
"""

from __future__ import annotations

from typing import Any, Sequence

import torch
from torch import nn
from torchvision.models.detection import MaskRCNN
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor
from torchvision.models.detection.mask_rcnn import MaskRCNNPredictor
from torchvision.ops import MultiScaleRoIAlign

from fastsegm.models.taps import FeatureTaps


class PooledBoxHead(nn.Module):
    """res5 then global average pooling: (R, C, S, S) RoI features -> (R, C_d) F_d."""

    def __init__(self, res5: nn.Module) -> None:
        super().__init__()
        self.res5 = res5
        self.pool = nn.AdaptiveAvgPool2d(1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.flatten(self.pool(self.res5(x)), 1)


class FlattenedBoxHead(nn.Module):
    """res5 then a fully connected layer + ReLU on its whole (C, S/2, S/2) output -> (R, C_d) F_d.

    Keeps the RoI's spatial layout that a global average pool discards (shape cues).
    """

    def __init__(self, res5: nn.Module, in_features: int, out_features: int) -> None:
        super().__init__()
        self.res5 = res5
        self.fc = nn.Linear(in_features, out_features)
        self.relu = nn.ReLU(inplace=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.relu(self.fc(torch.flatten(self.res5(x), 1)))


def c4_taps(anchor_sizes: Sequence[int], aspect_ratios: Sequence[float]) -> FeatureTaps:
    """The taps of a C4 model: torchvision's module names, A = sizes x ratios, one level.

    The anchor-type index at a location is `ratio_index * len(anchor_sizes) + size_index`
    (torchvision's `AnchorGenerator` order).
    """
    return FeatureTaps(num_anchor_types=len(anchor_sizes) * len(aspect_ratios), num_levels=1)


def build_c4_mask_rcnn(backbone: nn.Module, res5: nn.Module, res5_channels: int, num_classes: int,
                       mask_channels: int, anchor_sizes: Sequence[int],
                       aspect_ratios: Sequence[float], box_pool_size: int, sampling_ratio: int,
                       box_head: nn.Module | None = None, box_features: int | None = None,
                       **maskrcnn_kwargs: Any) -> MaskRCNN:
    """Assemble a C4 Mask R-CNN.

    backbone: (B, 3, H, W) -> (B, C, H/s, W/s), with `out_channels` = C. res5: (R, C, S, S) ->
    (R, res5_channels, S/2, S/2). num_classes: including background. mask_channels: C_s.
    anchor_sizes (pixels) x aspect_ratios (height / width): the anchor types of the one level.
    box_pool_size: RoIAlign bins of the box head (the mask head's are 14, so F_s is 14x14).
    box_head / box_features: another box head built on `res5` and its output width C_d
    (default: `PooledBoxHead(res5)`, C_d = res5_channels).
    maskrcnn_kwargs: passed to torchvision's `MaskRCNN` (sizes, RPN and box settings).
    """
    anchors = AnchorGenerator((tuple(int(s) for s in anchor_sizes),),
                              (tuple(float(r) for r in aspect_ratios),))
    return MaskRCNN(
        backbone,
        num_classes=None,  # torchvision wants None when both predictors are given
        rpn_anchor_generator=anchors,
        box_roi_pool=MultiScaleRoIAlign(["0"], output_size=box_pool_size, sampling_ratio=sampling_ratio),
        box_head=box_head if box_head is not None else PooledBoxHead(res5),
        box_predictor=FastRCNNPredictor(box_features or res5_channels, num_classes),
        mask_roi_pool=MultiScaleRoIAlign(["0"], output_size=14, sampling_ratio=sampling_ratio),
        mask_head=res5,
        mask_predictor=MaskRCNNPredictor(res5_channels, mask_channels, num_classes),
        **maskrcnn_kwargs,
    )
