"""RoI labelling and sampling for the On-line Detection (docs/method.md#sampling, F_d).

RoIs are the proposals plus the GT boxes. A RoI is a positive of class c (and a regression
sample) when its arg-max GT is of class c with IoU > 0.6 (the paper's rule, `positives="iou"`);
with `positives="gt"` (the authors' code default) the classifier positives are the GT boxes only,
and the IoU rule picks the regression samples alone. For every class present in the image
the negatives are RoIs with IoU < 0.3 to every GT of that class, k sampled without replacement;
for the classes absent from the image one per-image *buffer* of k random RoIs serves them all
(docs/method.md#departures). Vectorised: one IoU matrix, per-class maxima by a scatter over the
GT axis.
"""

from __future__ import annotations

import dataclasses

import torch
from torchvision.ops import box_iou

from fastsegm.features.box_deltas import encode_deltas
from fastsegm.features.sampling import sample_per_group


@dataclasses.dataclass
class RoiLabels:
    """Labels of R RoIs against G GT boxes.

    positive_class: (R,) int64 class id of which the RoI is a positive, 0 if none.
    matched_gt: (R,) int64 arg-max GT (-1 when the image has no GT).
    present_classes: (C_p,) int64 classes with a GT in the image, ascending.
    negative_of: (R, C_p) bool, RoI is a negative candidate of present class j.
    """

    positive_class: torch.Tensor
    matched_gt: torch.Tensor
    present_classes: torch.Tensor
    negative_of: torch.Tensor


def label_rois(rois: torch.Tensor, gt_boxes: torch.Tensor, gt_labels: torch.Tensor,
               pos_iou: float = 0.6, neg_iou: float = 0.3) -> RoiLabels:
    """Label RoIs for the per-class detection classifiers.

    rois: (R, 4), gt_boxes: (G, 4) float `[x1, y1, x2, y2]`; gt_labels: (G,) int64 class ids >= 1.
    Positive of class c: IoU with the arg-max GT > pos_iou and that GT has class c.
    Negative candidate of a present class c: IoU < neg_iou with every GT of class c.
    """
    r = rois.shape[0]
    device = rois.device
    if gt_boxes.shape[0] == 0:
        return RoiLabels(torch.zeros(r, dtype=torch.int64, device=device),
                         torch.full((r,), -1, dtype=torch.int64, device=device),
                         torch.zeros(0, dtype=torch.int64, device=device),
                         torch.zeros(r, 0, dtype=torch.bool, device=device))
    gt_labels = gt_labels.to(device=device, dtype=torch.int64)
    iou = box_iou(rois, gt_boxes.to(rois.dtype))
    max_iou, arg_max = iou.max(dim=1)
    positive_class = torch.where(max_iou > pos_iou, gt_labels[arg_max], torch.zeros_like(arg_max))
    present, class_of_gt = torch.unique(gt_labels, return_inverse=True)
    class_max = torch.zeros(r, present.shape[0], dtype=iou.dtype, device=device)
    class_max.scatter_reduce_(1, class_of_gt[None, :].expand(r, -1), iou, reduce="amax")
    return RoiLabels(positive_class, arg_max, present, class_max < neg_iou)


@dataclasses.dataclass
class RoiSamples:
    """The F_d samples of one image, as rows of its selected RoIs.

    rois: (S,) int64 indices (into the image's proposals + GT list) of the distinct selected RoIs,
    whose F_d vectors are stored. pos_row / pos_class / pos_target: (P,), (P,), (P, 4) positives
    with box deltas (`encode_deltas`) to their arg-max GT. neg_row / neg_class: (Q,) sampled negatives of the
    present classes. buffer_row: (B,) the shared per-image buffer for the absent classes.
    reg_row / reg_class / reg_target: the regression samples when they are not the positives
    (`positives="gt"`), else None.
    """

    rois: torch.Tensor
    pos_row: torch.Tensor
    pos_class: torch.Tensor
    pos_target: torch.Tensor
    neg_row: torch.Tensor
    neg_class: torch.Tensor
    buffer_row: torch.Tensor
    reg_row: torch.Tensor | None = None
    reg_class: torch.Tensor | None = None
    reg_target: torch.Tensor | None = None


#: How the detection classifiers' positives are chosen: "iou" (the paper: IoU > det_pos_iou with
#: the arg-max GT, which are also the regression samples) or "gt" (the authors' code: the GT
#: boxes only; the regression samples keep the IoU rule).
DETECTION_POSITIVES = ("iou", "gt")


def check_detection_positives(positives: str) -> str:
    """`positives` if it is one of DETECTION_POSITIVES, else ValueError naming det_positives."""
    if positives not in DETECTION_POSITIVES:
        raise ValueError(f"det_positives must be one of {list(DETECTION_POSITIVES)}, got {positives!r}")
    return positives


def sample_rois(rois: torch.Tensor, gt_boxes: torch.Tensor, gt_labels: torch.Tensor, quota: int,
                generator: torch.Generator, pos_iou: float = 0.6, neg_iou: float = 0.3,
                positives: str = "iou") -> RoiSamples:
    """Label one image's RoIs and sample `quota` negatives per present class and for the buffer.

    rois: (R, 4) proposals with the GT boxes appended (the last G rows); gt_boxes (G, 4);
    gt_labels (G,). Positives are all kept: with positives="iou" the RoIs of `label_rois`
    (also the regression samples), with positives="gt" the G appended GT rows with their own
    labels (the regression samples, in reg_*, are then the RoIs of `label_rois`). Sampling is
    uniform without replacement (all candidates when fewer than `quota`), the same draws with
    either rule; the buffer is drawn from all R RoIs. Raises ValueError for another `positives`.
    """
    check_detection_positives(positives)
    labels = label_rois(rois, gt_boxes, gt_labels, pos_iou, neg_iou)
    device = rois.device
    pos = torch.nonzero(labels.positive_class).squeeze(1)
    reg = None
    if positives == "gt":
        num_gt = gt_boxes.shape[0]
        if rois.shape[0] < num_gt:
            raise ValueError(f"det_positives 'gt' needs the {num_gt} GT boxes appended to the RoIs, "
                             f"got {rois.shape[0]} RoIs")
        reg, pos = pos, torch.arange(rois.shape[0] - num_gt, rois.shape[0], device=device)
    pair_roi, pair_class = torch.nonzero(labels.negative_of, as_tuple=True)
    chosen_pairs = sample_per_group(pair_class, quota, generator)
    neg = pair_roi[chosen_pairs]
    neg_class = labels.present_classes[pair_class[chosen_pairs]]
    all_rois = torch.zeros(rois.shape[0], dtype=torch.int64, device=device)
    buffer = sample_per_group(all_rois, quota, generator)
    extra = [] if reg is None else [reg]
    unique_rois, inverse = torch.unique(torch.cat([pos, neg, buffer, *extra]), return_inverse=True)
    pos_row, neg_row, buffer_row, *reg_row = torch.split(
        inverse, [pos.shape[0], neg.shape[0], buffer.shape[0], *[r.shape[0] for r in extra]])
    if reg is None:
        return RoiSamples(unique_rois, pos_row, labels.positive_class[pos],
                          _deltas(rois, gt_boxes, labels.matched_gt, pos), neg_row, neg_class, buffer_row)
    gt_labels = gt_labels.to(device=device, dtype=torch.int64)
    return RoiSamples(unique_rois, pos_row, gt_labels.reshape(-1),
                      torch.zeros(pos.shape[0], 4, dtype=torch.float32, device=device), neg_row, neg_class,
                      buffer_row, reg_row[0], labels.positive_class[reg],
                      _deltas(rois, gt_boxes, labels.matched_gt, reg))


def _deltas(rois: torch.Tensor, gt_boxes: torch.Tensor, matched_gt: torch.Tensor,
            rows: torch.Tensor) -> torch.Tensor:
    """Box deltas of the RoIs `rows` to their arg-max GT ((0, 4) when there are none)."""
    if rows.shape[0]:
        return encode_deltas(rois[rows], gt_boxes[matched_gt[rows]])
    return torch.zeros(0, 4, dtype=torch.float32, device=rois.device)
