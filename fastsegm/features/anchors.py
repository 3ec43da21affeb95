"""Anchor labelling and sampling for the On-line RPN (docs/method.md#sampling, F_r).

Anchors fully inside the image are matched to the GT boxes by IoU: positives have max IoU > 0.7,
plus, for every GT, the anchor(s) with the highest IoU to it (all ties, as in Faster R-CNN; no
GT is skipped, unlike the authors' code: docs/method.md#departures); negatives have max IoU < 0.3
and are sampled, k per anchor type, without replacement. Regression targets are the deltas of
docs/method.md#box-refinement to the arg-max GT.
Everything is vectorised over anchors (one IoU matrix, no Python loop over anchors).
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import torch
from torchvision.ops import box_iou

from fastsegm.features.box_deltas import encode_deltas
from fastsegm.features.sampling import sample_per_group


def anchor_layout(anchors_per_location: Sequence[int], grid_sizes: Sequence[tuple[int, int]],
                  device: torch.device | str = "cpu") -> tuple[torch.Tensor, torch.Tensor]:
    """Anchor type and feature-map location of every anchor, in torchvision's anchor order.

    torchvision lists, per level, locations row-major (y, x) and, inside a location, its A_l
    anchors (ratio-major, size-minor). anchors_per_location: A_l per level; grid_sizes: (H_l, W_l).
    Returns (types, locations), each (sum_l H_l W_l A_l,) int64: type = (sum of A of the levels
    before) + index inside the location (= level * A + ratio for FPN, 0..14 for C4); location =
    (sum of H W of the levels before) + y * W_l + x, the row of the level-concatenated F_r map.
    """
    types, locations = [], []
    type_offset = location_offset = 0
    for num_anchors, (height, width) in zip(anchors_per_location, grid_sizes):
        count = int(height) * int(width)
        local = torch.arange(count * num_anchors, device=device)
        types.append(type_offset + local % num_anchors)
        locations.append(location_offset + local // num_anchors)
        type_offset += num_anchors
        location_offset += count
    return torch.cat(types), torch.cat(locations)


@dataclasses.dataclass
class AnchorLabels:
    """Per-anchor labels, all (N,): positive, negative, regression (bool); matched_gt (int64,
    the arg-max GT index, -1 for anchors outside the image or when the image has no GT)."""

    positive: torch.Tensor
    negative: torch.Tensor
    regression: torch.Tensor
    matched_gt: torch.Tensor


def inside_image(boxes: torch.Tensor, image_size: tuple[int, int]) -> torch.Tensor:
    """(N,) bool: box fully inside an image of (height, width), continuous coordinates."""
    height, width = image_size
    return (boxes[:, 0] >= 0) & (boxes[:, 1] >= 0) & (boxes[:, 2] <= width) & (boxes[:, 3] <= height)


def label_anchors(anchors: torch.Tensor, image_size: tuple[int, int], gt_boxes: torch.Tensor,
                  pos_iou: float = 0.7, neg_iou: float = 0.3,
                  reg_iou: float | None = None) -> AnchorLabels:
    """Label anchors as in Faster R-CNN's RPN, with the best-anchor rule applied to every GT.

    anchors: (N, 4) and gt_boxes: (G, 4) float `[x1, y1, x2, y2]` in the network's input frame.
    image_size: (height, width) of the (resized, unpadded) image. Only anchors fully inside it
    get a label. Positive: max IoU > pos_iou, or among the highest-IoU anchors of some GT (all
    ties; a GT that no inside anchor overlaps has none). Negative: max IoU < neg_iou and not
    positive. Regression samples: the positives when reg_iou is None (authors' config), else
    max IoU > reg_iou.
    """
    n = anchors.shape[0]
    device = anchors.device
    inside = torch.nonzero(inside_image(anchors, image_size)).squeeze(1)
    positive = torch.zeros(n, dtype=torch.bool, device=device)
    negative = torch.zeros(n, dtype=torch.bool, device=device)
    regression = torch.zeros(n, dtype=torch.bool, device=device)
    matched = torch.full((n,), -1, dtype=torch.int64, device=device)
    if gt_boxes.shape[0] == 0:
        negative[inside] = True
        return AnchorLabels(positive, negative, regression, matched)
    iou = box_iou(anchors[inside], gt_boxes.to(anchors.dtype))
    max_iou, arg_max = iou.max(dim=1)
    best_per_gt = iou.max(dim=0).values
    # Equality against the column maxima taken from the same matrix is exact: every tie counts.
    is_best = ((iou == best_per_gt[None, :]) & (best_per_gt[None, :] > 0)).any(dim=1)
    pos_inside = (max_iou > pos_iou) | is_best
    positive[inside] = pos_inside
    negative[inside] = (max_iou < neg_iou) & ~pos_inside
    regression[inside] = pos_inside if reg_iou is None else max_iou > reg_iou
    matched[inside] = arg_max
    return AnchorLabels(positive, negative, regression, matched)


@dataclasses.dataclass
class RpnSamples:
    """The F_r samples of one image, as rows of its selected feature-map locations.

    locations: (L,) int64 distinct level-concatenated locations whose F_r vectors are stored
    (anchors of different types at one location share one vector). pos_row / pos_type: (P,)
    row in `locations` and anchor type of each positive; pos_target: (P, 4) float32 box
    deltas (`encode_deltas`).
    neg_row / neg_type: (Q,) the sampled negatives. reg_*: the regression samples when they differ
    from the positives (reg_iou set), else None.
    """

    locations: torch.Tensor
    pos_row: torch.Tensor
    pos_type: torch.Tensor
    pos_target: torch.Tensor
    neg_row: torch.Tensor
    neg_type: torch.Tensor
    reg_row: torch.Tensor | None = None
    reg_type: torch.Tensor | None = None
    reg_target: torch.Tensor | None = None


def sample_rpn(anchors: torch.Tensor, types: torch.Tensor, locations: torch.Tensor,
               image_size: tuple[int, int], gt_boxes: torch.Tensor, quota: int,
               generator: torch.Generator, pos_iou: float = 0.7, neg_iou: float = 0.3,
               reg_iou: float | None = None) -> RpnSamples:
    """Label the anchors of one image and sample `quota` negatives per anchor type.

    anchors: (N, 4); types, locations: (N,) from `anchor_layout`; gt_boxes: (G, 4).
    All positives are kept; negatives are drawn uniformly without replacement (all of them
    when a type has fewer than `quota`). Returns an `RpnSamples`.
    """
    labels = label_anchors(anchors, image_size, gt_boxes, pos_iou, neg_iou, reg_iou)
    pos = torch.nonzero(labels.positive).squeeze(1)
    neg_candidates = torch.nonzero(labels.negative).squeeze(1)
    neg = neg_candidates[sample_per_group(types[neg_candidates], quota, generator)]
    reg = None if reg_iou is None else torch.nonzero(labels.regression).squeeze(1)
    chosen = [pos, neg] + ([] if reg is None else [reg])
    unique_locations, inverse = torch.unique(locations[torch.cat(chosen)], return_inverse=True)
    rows = torch.split(inverse, [c.shape[0] for c in chosen])

    def targets(index: torch.Tensor) -> torch.Tensor:
        if index.shape[0] == 0:
            return torch.zeros(0, 4, dtype=torch.float32, device=anchors.device)
        return encode_deltas(anchors[index], gt_boxes[labels.matched_gt[index]])

    samples = RpnSamples(unique_locations, rows[0], types[pos], targets(pos), rows[1], types[neg])
    if reg is not None:
        samples.reg_row, samples.reg_type, samples.reg_target = rows[2], types[reg], targets(reg)
    return samples
