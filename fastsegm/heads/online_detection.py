"""On-line Detection: per-class kernel scores and RLS boxes in place of the box predictor.

For each proposal, class c's head scores the normalised F_d and class c's RLS regressors give
deltas from the raw F_d. The deltas use box-coder weights (1, 1, 1, 1)
(docs/method.md#box-refinement), not the (10, 10, 5, 5) of torchvision's RoI heads, so
torchvision's `postprocess_detections` does not apply; `postprocess_online_detections` is its
counterpart: decode per class, clip to the image, keep score > -2, per-class NMS 0.3, at most 100
detections, raw scores kept (docs/method.md#detection).
"""

from __future__ import annotations

import math
from typing import Sequence

import torch
from torchvision.models.detection._utils import BoxCoder
from torchvision.ops import boxes as box_ops

from fastsegm.heads.modules import NO_MODEL_SCORE, OnlineModule

#: dw, dh clamp before exp(): torchvision's value, used by its RPN as well.
DELTA_CLAMP = math.log(1000.0 / 16)
DETECTION_NMS_THRESH = 0.3
DETECTIONS_PER_IMAGE = 100
#: Boxes narrower or lower than this (pixels) after clipping are dropped, as torchvision does.
MIN_BOX_SIZE = 1e-2

_UNIT_CODER = BoxCoder(weights=(1.0, 1.0, 1.0, 1.0), bbox_xform_clip=DELTA_CLAMP)


def decode_boxes(deltas: torch.Tensor, boxes: torch.Tensor) -> torch.Tensor:
    """Apply R-CNN deltas with weights 1 to boxes.

    deltas: (N, 4) (t_x, t_y, t_w, t_h); boxes: (N, 4) [x1, y1, x2, y2] continuous.
    Returns (N, 4) boxes: centre moved by (t_x w, t_y h), size scaled by exp(t_w), exp(t_h)
    (t_w, t_h clamped at log(1000/16)).
    """
    if deltas.shape != boxes.shape or deltas.ndim != 2 or deltas.shape[1] != 4:
        raise ValueError(f"decode_boxes: deltas {tuple(deltas.shape)} and boxes {tuple(boxes.shape)} "
                         "must both be (N, 4)")
    return _UNIT_CODER.decode_single(deltas, boxes.to(deltas.dtype))


def postprocess_online_detections(proposals: torch.Tensor, scores: torch.Tensor, deltas: torch.Tensor,
                                  class_ids: Sequence[int], image_size: tuple[int, int],
                                  score_threshold: float = NO_MODEL_SCORE,
                                  nms_thresh: float = DETECTION_NMS_THRESH,
                                  detections_per_image: int = DETECTIONS_PER_IMAGE,
                                  ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Turn per-class scores and deltas of one image's proposals into final detections.

    proposals: (R, 4) [x1, y1, x2, y2]; scores: (R, C) raw scores; deltas: (R, C, 4), column j
    belonging to class `class_ids[j]`; image_size: (height, width) the boxes are clipped to.
    Returns (boxes (N, 4) float, scores (N,) raw, labels (N,) int64), N <= detections_per_image,
    sorted by descending score; a (proposal, class) pair is kept when score > score_threshold,
    its clipped box is at least MIN_BOX_SIZE wide and high, and it survives NMS among its class.
    """
    num_rois, num_classes = scores.shape
    if tuple(deltas.shape) != (num_rois, num_classes, 4) or tuple(proposals.shape) != (num_rois, 4):
        raise ValueError(f"postprocess: proposals {tuple(proposals.shape)}, scores {tuple(scores.shape)}, "
                         f"deltas {tuple(deltas.shape)} do not match (R, 4), (R, C), (R, C, 4)")
    if len(class_ids) != num_classes:
        raise ValueError(f"postprocess: {len(class_ids)} class ids for {num_classes} score columns")
    device = scores.device
    expanded = proposals.to(deltas.dtype)[:, None, :].expand(num_rois, num_classes, 4).reshape(-1, 4)
    boxes = decode_boxes(deltas.reshape(-1, 4), expanded)
    boxes = box_ops.clip_boxes_to_image(boxes, image_size)
    labels = torch.as_tensor(list(class_ids), dtype=torch.int64, device=device).repeat(num_rois)
    flat_scores = scores.reshape(-1)

    keep = torch.where(flat_scores > score_threshold)[0]
    boxes, flat_scores, labels = boxes[keep], flat_scores[keep], labels[keep]
    keep = box_ops.remove_small_boxes(boxes, MIN_BOX_SIZE)
    boxes, flat_scores, labels = boxes[keep], flat_scores[keep], labels[keep]
    keep = box_ops.batched_nms(boxes, flat_scores, labels, nms_thresh)[:detections_per_image]
    return boxes[keep], flat_scores[keep], labels[keep]


def detection_outputs(detection: OnlineModule, box_features: torch.Tensor,
                      class_ids: Sequence[int]) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-class raw scores (R, C) on normalised F_d and RLS deltas (R, C, 4) from raw F_d.

    box_features: (R, d) F_d of the proposals; class_ids: the C classes, in column order.
    """
    detection.check_features(box_features, "On-line Detection")
    normalized = detection.normalize(box_features)
    scores = detection.classifier_scores(normalized, class_ids)
    deltas = detection.regression_deltas(box_features, normalized, class_ids)
    return scores, deltas
