"""Assigning detections to ground truth (docs/evaluation.md): the VOC greedy rule, per class.

Each detection goes to its highest-IoU ground-truth instance of the same class in the same image
(an IoU tie goes to the instance listed first in the ground-truth file). In claim order (descending
score; see `fastsegm.evaluation.ranking` for how equal scores are ordered), a detection is a true
positive if that IoU is >= the threshold and its instance is not yet taken, else a false positive. A detection whose instance is taken is a false positive
even if another instance would have matched (as in the VOC devkit).

Box IoUs are float64 (`box_iou`); mask IoUs are the pixel IoUs of the full-image masks, computed by
pycocotools on the RLEs for same-class pairs of one image only, without decoding a mask. Under the
`authors` AP convention (`float32=True`) both are the authors' evaluator's float32 values instead:
boxes by `authors_box_iou`, mask IoUs rounded to float32 and NaN for two empty masks (their 0 / 0),
which numpy's argmax and comparisons then treat as theirs do (docs/evaluation.md).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from fastsegm.evaluation.box_iou import authors_box_iou, box_iou, xywh_to_xyxy
from fastsegm.evaluation.ground_truth import GroundTruth
from fastsegm.evaluation.predictions import Detections


@dataclasses.dataclass(frozen=True)
class BestMatches:
    """Each detection's best ground-truth candidate.

    gt_index: (D,) int64 index into the ground-truth annotations, -1 where the image has no
    ground truth of the detection's class. iou: (D,) float64 (float32 for the authors' arithmetic),
    0 where gt_index is -1.
    """

    gt_index: np.ndarray
    iou: np.ndarray


def best_matches(gt: GroundTruth, dets: Detections, convention: str = "continuous",
                 progress: bool = True, float32: bool = False) -> dict[str, BestMatches]:
    """Best same-class, same-image ground truth of every detection, for boxes and for masks.

    convention: the box convention of `box_iou`. float32: the authors' evaluator's IoUs (float32,
    `authors_box_iou` for boxes; needs convention "authors" and the detections' mask areas).
    Returns {"bbox": BestMatches, "segm": BestMatches}. Raises ValueError for float32 with another
    box convention.
    """
    from pycocotools import mask as mask_utils
    from fastsegm.progress import tqdm

    if float32 and convention != "authors":
        raise ValueError(f"the authors' float32 IoUs use their box convention 'authors', not {convention!r}")
    if float32 and dets.areas is None:
        raise ValueError("the authors' float32 mask IoUs need the detections' mask areas (load_predictions)")
    n = len(dets)
    dtype = np.float32 if float32 else np.float64
    result = {kind: BestMatches(np.full(n, -1, np.int64), np.zeros(n, dtype))
              for kind in ("bbox", "segm")}
    if n == 0:
        return result
    gt_boxes, det_boxes = xywh_to_xyxy(gt.boxes_xywh), xywh_to_xyxy(dets.boxes_xywh)
    det_groups = dict(_groups(dets.image_id, dets.category_id))
    for key, gt_members in tqdm(_groups(gt.image_id, gt.category_id), desc="evaluate: matching",
                                unit="group", disable=not progress, leave=False, stage=True):
        det_members = det_groups.get(key)
        if det_members is None:
            continue
        mask_iou = np.asarray(mask_utils.iou([dets.rles[j] for j in det_members],
                                             [gt.rles[j] for j in gt_members],
                                             [0] * len(gt_members)), dtype=np.float64)
        mask_iou = mask_iou.reshape(len(det_members), len(gt_members))
        if float32:
            mask_iou = mask_iou.astype(np.float32)
            mask_iou[(dets.areas[det_members][:, None] == 0) & (gt.areas[gt_members][None, :] == 0)] = np.nan
            ious = {"bbox": authors_box_iou(det_boxes[det_members], gt_boxes[gt_members]), "segm": mask_iou}
        else:
            ious = {"bbox": box_iou(det_boxes[det_members], gt_boxes[gt_members], convention), "segm": mask_iou}
        for kind, iou in ious.items():
            iou = iou.reshape(len(det_members), len(gt_members))
            best = iou.argmax(axis=1)
            result[kind].gt_index[det_members] = gt_members[best]
            result[kind].iou[det_members] = iou[np.arange(len(det_members)), best]
    return result


def true_positives(order: np.ndarray, matches: BestMatches, threshold: float) -> np.ndarray:
    """The greedy VOC assignment at one IoU threshold.

    order: detection indices in the order they claim instances (`ranking.orders`; any order that keeps
    each image's order of its detections gives the same result). Returns (D,) bool, True for the
    true positives: the first detection, in that order, whose best instance is that instance with
    IoU >= threshold; every later detection with the same best instance is a false positive. The
    comparison is "not below the threshold" in the IoUs' own dtype, as the authors' evaluator makes
    it (`iou < threshold` marks a miss), so a float32 NaN IoU is a hit there too.
    """
    iou = matches.iou[order]
    ranked = order[~(iou < np.asarray(threshold, dtype=iou.dtype)) & (matches.gt_index[order] >= 0)]
    # np.unique's first occurrences are the highest-ranked claim on each instance.
    _, first = np.unique(matches.gt_index[ranked], return_index=True)
    is_tp = np.zeros(order.size, dtype=bool)
    is_tp[ranked[first]] = True
    return is_tp


def _groups(image_id: np.ndarray, category_id: np.ndarray) -> list[tuple[tuple[int, int], np.ndarray]]:
    """(image id, category id) -> member indices (in file order), for each pair that occurs."""
    if image_id.size == 0:
        return []
    order = np.lexsort((category_id, image_id))  # stable: members keep their file order
    img, cat = image_id[order], category_id[order]
    cuts = np.flatnonzero((img[1:] != img[:-1]) | (cat[1:] != cat[:-1])) + 1
    starts = np.concatenate(([0], cuts)).tolist()
    stops = np.concatenate((cuts, [order.size])).tolist()
    return [((int(img[a]), int(cat[a])), order[a:b]) for a, b in zip(starts, stops)]
