"""COCO-style AP at the VOC thresholds from pycocotools, reported beside the VOC07 mAP as a check.

pycocotools' COCOeval is run for boxes and masks with `iouThrs` = the evaluation's thresholds, the
"all" area range only and at most 100 detections per image and class (COCO's default cap); AP at
threshold t is the mean of `eval['precision'][t, :, k, 0, 0]` over the 101 recall points and the
classes k that have ground truth, as COCOeval.summarize computes it. COCO boxes are continuous
(pycocotools' own box IoU), whatever box convention the VOC numbers use, and COCO ignores what
matches an `iscrowd` region, where the VOC numbers count every instance.
"""

from __future__ import annotations

import contextlib
import io
from typing import Any, Sequence

import numpy as np

from fastsegm.evaluation.ground_truth import GroundTruth
from fastsegm.evaluation.predictions import Detections

#: COCO's per-image cap on detections (COCOeval's largest default maxDets).
COCO_MAX_DETS = 100


def coco_average_precision(gt: GroundTruth, dets: Detections,
                           thresholds: Sequence[float] = (0.5, 0.7)) -> dict[str, float]:
    """COCO AP (percent) per IoU type and threshold: keys like "AP50_bbox", "AP70_segm".

    With no detection at all every AP is 0 (pycocotools cannot load an empty results list).
    """
    keys = [(iou_type, t) for iou_type in ("bbox", "segm") for t in thresholds]
    if len(dets) == 0:
        return {_key(iou_type, t): 0.0 for iou_type, t in keys}
    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval

    with contextlib.redirect_stdout(io.StringIO()):  # pycocotools prints its progress
        coco_gt = COCO()
        coco_gt.dataset = _coco_dataset(gt)
        coco_gt.createIndex()
        coco_dt = coco_gt.loadRes(_coco_results(dets))
        result = {}
        for iou_type in ("bbox", "segm"):
            evaluator = COCOeval(coco_gt, coco_dt, iouType=iou_type)
            evaluator.params.iouThrs = np.asarray(thresholds, dtype=np.float64)
            evaluator.params.areaRng = [[0.0, 1e10]]
            evaluator.params.areaRngLbl = ["all"]
            evaluator.params.maxDets = [COCO_MAX_DETS]
            evaluator.evaluate()
            evaluator.accumulate()
            precision = evaluator.eval["precision"]  # (T, R, K, A, M); -1 = class without GT
            for t_index, t in enumerate(thresholds):
                values = precision[t_index, :, :, 0, 0]
                values = values[values > -1]
                result[_key(iou_type, t)] = 100.0 * float(values.mean()) if values.size else None
    return result


def _key(iou_type: str, threshold: float) -> str:
    return f"AP{round(100 * threshold)}_{iou_type}"


def _coco_dataset(gt: GroundTruth) -> dict[str, Any]:
    """The ground truth as a pycocotools dataset; annotation ids renumbered 1..N (COCOeval reads
    an id of 0 as "unmatched")."""
    return {
        "images": [{"id": int(i), "height": int(h), "width": int(w)}
                   for i, h, w in zip(gt.image_ids, gt.heights, gt.widths)],
        "categories": [{"id": int(c), "name": name}
                       for c, name in zip(gt.category_ids, gt.category_names)],
        "annotations": [{"id": k + 1, "image_id": int(gt.image_id[k]),
                         "category_id": int(gt.category_id[k]), "bbox": gt.boxes_xywh[k].tolist(),
                         "area": float(gt.areas[k]), "iscrowd": int(gt.iscrowd[k]),
                         "segmentation": gt.rles[k]} for k in range(gt.image_id.size)],
    }


def _coco_results(dets: Detections) -> list[dict[str, Any]]:
    """Fresh result dicts (loadRes writes into the dicts it is given)."""
    boxes, scores = dets.boxes_xywh.tolist(), dets.scores.tolist()
    image_ids, category_ids = dets.image_id.tolist(), dets.category_id.tolist()
    return [{"image_id": image_ids[k], "category_id": category_ids[k], "bbox": boxes[k],
             "score": scores[k], "segmentation": dets.rles[k]} for k in range(len(dets))]
