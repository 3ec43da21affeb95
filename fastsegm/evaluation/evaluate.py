"""`evaluate`: ground truth + predictions -> the metrics dict of METRICS.json (SPEC.md s9).

The one scoring path of every method and baseline: VOC07 11-point mAP at IoU 0.5 and 0.7 for boxes
and masks (percent), the AP of each class, counts, the box convention, the pycocotools COCO AP at
the same thresholds as a cross-check, and the run's `meta`.
"""

from __future__ import annotations

import logging
import os
import time
from typing import Any, Mapping, Sequence

import numpy as np

from fastsegm.evaluation.box_iou import check_convention
from fastsegm.evaluation.coco_crosscheck import coco_average_precision
from fastsegm.evaluation.ground_truth import GroundTruth, load_ground_truth
from fastsegm.evaluation.matching import best_matches, rank_order, true_positives
from fastsegm.evaluation.predictions import load_predictions
from fastsegm.evaluation.voc_ap import eleven_point_ap
from fastsegm.provenance import RunMeta

log = logging.getLogger(__name__)

#: The IoU thresholds of the paper's mAP50 and mAP70.
IOU_THRESHOLDS = (0.5, 0.7)
#: The four headline metrics, in the order the paper's tables give them.
METRIC_KEYS = ("mAP50_bbox", "mAP50_segm", "mAP70_bbox", "mAP70_segm")


def evaluate(gt: GroundTruth | Mapping[str, Any] | str | os.PathLike,
             predictions: Sequence[Any] | str | os.PathLike,
             box_convention: str = "continuous",
             meta: RunMeta | Mapping[str, Any] | None = None,
             coco: bool = True, progress: bool = True) -> dict[str, Any]:
    """Score COCO results against COCO instances ground truth.

    gt: a COCO instances dict or JSON path (segmentations as polygons or RLE), or a GroundTruth
    already loaded (to score many prediction files against one test set). predictions: a COCO
    results list or JSON path (image_id, category_id, bbox `[x, y, w, h]`, score, segmentation RLE).
    box_convention: "continuous", "voc" or "authors" (see `fastsegm.evaluation.box_iou`). meta: the
    run's RunMeta (or a dict of its fields); missing fields are null. coco: run the pycocotools
    cross-check (most of the time on a large test set). progress: show a tqdm bar.

    Returns {mAP50_bbox, mAP50_segm, mAP70_bbox, mAP70_segm (percent; mean over the classes that
    have ground truth), per_class {name: {category_id, num_gt, num_detections, AP50_bbox, ...}}
    (AP null for a class without ground truth), num_images, num_gt, num_detections,
    num_classes_with_gt, box_convention, ap ("voc07_11point"), coco {AP50_bbox, ...} or None, meta}.
    Raises FileNotFoundError / ValueError (naming the entry) for missing or bad input.
    """
    check_convention(box_convention)
    run_meta = meta if isinstance(meta, RunMeta) else RunMeta.from_dict(meta or {})
    started = time.perf_counter()
    truth = gt if isinstance(gt, GroundTruth) else load_ground_truth(gt)
    dets = load_predictions(predictions, truth)
    loaded = time.perf_counter()

    matches = best_matches(truth, dets, box_convention, progress=progress)
    order = rank_order(dets)
    ranked_category = dets.category_id[order]
    num_gt = {int(c): int(n) for c, n in zip(*np.unique(truth.category_id, return_counts=True))}
    per_class: dict[str, dict[str, Any]] = {
        name: {"category_id": int(c), "num_gt": num_gt.get(int(c), 0),
               "num_detections": int((dets.category_id == c).sum())}
        for c, name in zip(truth.category_ids, truth.category_names)}
    for kind, kind_matches in matches.items():
        for threshold in IOU_THRESHOLDS:
            ranked_tp = true_positives(order, kind_matches, threshold)[order]
            for c, name in zip(truth.category_ids, truth.category_names):
                ap = eleven_point_ap(ranked_tp[ranked_category == c], num_gt.get(int(c), 0))
                per_class[name][_ap_key(kind, threshold)] = None if ap is None else 100.0 * ap
    matched = time.perf_counter()

    metrics: dict[str, Any] = {}
    for kind in ("bbox", "segm"):
        for threshold in IOU_THRESHOLDS:
            values = [entry[_ap_key(kind, threshold)] for entry in per_class.values()]
            values = [v for v in values if v is not None]
            metrics[f"m{_ap_key(kind, threshold)}"] = float(np.mean(values))
    metrics = {key: metrics[key] for key in METRIC_KEYS}
    metrics.update(
        per_class=per_class,
        num_images=int(truth.image_ids.size),
        num_gt=int(truth.image_id.size),
        num_detections=len(dets),
        num_classes_with_gt=len(num_gt),
        box_convention=box_convention,
        ap="voc07_11point",
        coco=coco_average_precision(truth, dets, IOU_THRESHOLDS) if coco else None,
        meta=run_meta.to_dict(),
    )
    log.info("evaluated %d detections on %d images: load %.1f s, VOC07 %.1f s, COCO %.1f s",
             len(dets), truth.image_ids.size, loaded - started, matched - loaded,
             time.perf_counter() - matched)
    return metrics


def _ap_key(kind: str, threshold: float) -> str:
    return f"AP{round(100 * threshold)}_{kind}"
