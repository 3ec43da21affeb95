"""Box IoU under the three pixel conventions the evaluation can use (docs/evaluation.md).

fastsegm holds boxes as continuous `[x1, y1, x2, y2]` (x2 = x + w of the COCO `[x, y, w, h]`; the
tight box of a mask has x2 = last column + 1). The conventions differ only in how many pixels they
add to x2 and y2 before the continuous formula: area = (x2 - x1) * (y2 - y1), intersection width
= max(0, min(x2) - max(x1)), all in float64.

- `continuous` (the default): nothing added; a box's width is w.
- `voc`: +1 once, the PASCAL VOC devkit's `x2 - x1 + 1` (and chainercv's `bbox[:, 2:] += 1` before its
  continuous IoU), which read coordinates as integer pixel indices. Coordinates are not rounded.
- `authors`: +1 twice, the authors' evaluator (a chainercv copy that adds 1 to x2 and y2, then
  maskrcnn-benchmark's `boxlist_iou`, which adds 1 again, TO_REMOVE = 1), applied to the coordinates
  as fastsegm stores them: a box's width counts as w + 2.

Note on comparing with the paper: the authors fed that evaluator inclusive boxes (x2 = x + w - 1),
so on their own data its net effect was +1 pixel on the physical box, which is what `voc` computes
on fastsegm's continuous boxes; `authors` is their arithmetic on our coordinates.

`box_iou` computes every convention in float64. `authors_box_iou` is the authors' evaluator
operation for operation, in float32 as their box lists hold coordinates: the `authors` AP convention
uses it, so that identical detections give bit-identical IoUs, ties and threshold decisions
(docs/evaluation.md).
"""

from __future__ import annotations

import numpy as np

#: Pixels added to x2 and y2 by each convention before the continuous IoU.
BOX_CONVENTIONS: dict[str, int] = {"continuous": 0, "voc": 1, "authors": 2}


def check_convention(convention: str) -> int:
    """The pixel offset of a convention name; raises ValueError for an unknown one."""
    try:
        return BOX_CONVENTIONS[convention]
    except (KeyError, TypeError):
        raise ValueError(f"unknown box convention {convention!r}; expected one of "
                         f"{sorted(BOX_CONVENTIONS)}") from None


def xywh_to_xyxy(boxes: np.ndarray) -> np.ndarray:
    """COCO `[x, y, w, h]` (N, 4) -> continuous `[x1, y1, x2, y2]` (N, 4) float64."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    return np.concatenate([boxes[:, :2], boxes[:, :2] + boxes[:, 2:]], axis=1)


def box_iou(boxes_a: np.ndarray, boxes_b: np.ndarray, convention: str = "continuous") -> np.ndarray:
    """Pairwise IoU of two sets of continuous `[x1, y1, x2, y2]` boxes.

    boxes_a: (M, 4), boxes_b: (N, 4). Returns (M, N) float64. Two boxes whose union is empty (both
    of zero area) have IoU 0. Raises ValueError for an unknown convention.
    """
    offset = float(check_convention(convention))
    a = np.asarray(boxes_a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(boxes_b, dtype=np.float64).reshape(-1, 4)
    a_x2, a_y2 = a[:, 2] + offset, a[:, 3] + offset
    b_x2, b_y2 = b[:, 2] + offset, b[:, 3] + offset
    area_a = (a_x2 - a[:, 0]) * (a_y2 - a[:, 1])
    area_b = (b_x2 - b[:, 0]) * (b_y2 - b[:, 1])
    inter_w = np.minimum(a_x2[:, None], b_x2[None, :]) - np.maximum(a[:, None, 0], b[None, :, 0])
    inter_h = np.minimum(a_y2[:, None], b_y2[None, :]) - np.maximum(a[:, None, 1], b[None, :, 1])
    inter = np.clip(inter_w, 0.0, None) * np.clip(inter_h, 0.0, None)
    union = area_a[:, None] + area_b[None, :] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0, inter / union, 0.0)
    return iou


def authors_box_iou(boxes_a: np.ndarray, boxes_b: np.ndarray) -> np.ndarray:
    """Pairwise IoU as the authors' evaluator computes it, in float32, step by step.

    boxes_a: (M, 4), boxes_b: (N, 4) continuous `[x1, y1, x2, y2]` (any float dtype; cast to
    float32, exact for coordinates that came from a float32 network output). The steps: x2, y2 += 1
    (chainercv's copy, stored), then maskrcnn-benchmark's `boxlist_iou`: area = (x2 - x1 + 1) *
    (y2 - y1 + 1), intersection side = max(0, min(x2) - max(x1) + 1), IoU = inter / (area_a +
    area_b - inter), each operation rounded to float32 in that order. Returns (M, N) float32.
    """
    one = np.float32(1)
    a = np.asarray(boxes_a, dtype=np.float32).reshape(-1, 4).copy()
    b = np.asarray(boxes_b, dtype=np.float32).reshape(-1, 4).copy()
    a[:, 2:] += one
    b[:, 2:] += one
    area_a = (a[:, 2] - a[:, 0] + one) * (a[:, 3] - a[:, 1] + one)
    area_b = (b[:, 2] - b[:, 0] + one) * (b[:, 3] - b[:, 1] + one)
    lt = np.maximum(a[:, None, :2], b[None, :, :2])
    rb = np.minimum(a[:, None, 2:], b[None, :, 2:])
    wh = np.maximum(rb - lt + one, np.float32(0))
    inter = wh[:, :, 0] * wh[:, :, 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        return inter / (area_a[:, None] + area_b[None, :] - inter)
