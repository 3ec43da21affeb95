"""Box-regression targets of docs/method.md#box-refinement (R-CNN deltas, box-coder weights
1, 1, 1, 1)."""

from __future__ import annotations

import torch


def encode_deltas(boxes: torch.Tensor, gt: torch.Tensor) -> torch.Tensor:
    """Deltas that move `boxes` onto `gt`.

    boxes, gt: (N, 4) float continuous `[x1, y1, x2, y2]` (width = x2 - x1, no +1), positive size.
    Returns (N, 4) float32 (t_x, t_y, t_w, t_h): t_x = (g_cx - b_cx) / b_w,
    t_y = (g_cy - b_cy) / b_h, t_w = log(g_w / b_w), t_h = log(g_h / b_h).
    """
    boxes = boxes.to(torch.float32)
    gt = gt.to(torch.float32)
    bw = boxes[:, 2] - boxes[:, 0]
    bh = boxes[:, 3] - boxes[:, 1]
    gw = gt[:, 2] - gt[:, 0]
    gh = gt[:, 3] - gt[:, 1]
    bcx = boxes[:, 0] + 0.5 * bw
    bcy = boxes[:, 1] + 0.5 * bh
    gcx = gt[:, 0] + 0.5 * gw
    gcy = gt[:, 1] + 0.5 * gh
    return torch.stack(((gcx - bcx) / bw, (gcy - bcy) / bh, torch.log(gw / bw), torch.log(gh / bh)), dim=1)


def decode_deltas(boxes: torch.Tensor, deltas: torch.Tensor) -> torch.Tensor:
    """Inverse of `encode_deltas`: (N, 4) boxes and (N, 4) deltas -> (N, 4) `[x1, y1, x2, y2]`."""
    boxes = boxes.to(torch.float32)
    bw = boxes[:, 2] - boxes[:, 0]
    bh = boxes[:, 3] - boxes[:, 1]
    cx = boxes[:, 0] + 0.5 * bw + deltas[:, 0] * bw
    cy = boxes[:, 1] + 0.5 * bh + deltas[:, 1] * bh
    w = bw * torch.exp(deltas[:, 2])
    h = bh * torch.exp(deltas[:, 3])
    return torch.stack((cx - 0.5 * w, cy - 0.5 * h, cx + 0.5 * w, cy + 0.5 * h), dim=1)
