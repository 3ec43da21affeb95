"""`evaluate`: ground truth + predictions -> the metrics dict of METRICS.json (docs/evaluation.md).

The one scoring path of every method and baseline: VOC07 11-point mAP at IoU 0.5 and 0.7 for boxes
and masks (percent), the AP of each class, counts, the conventions used, a bootstrap interval over
test images for each mAP, the pycocotools COCO AP at the same thresholds as a cross-check, and the
run's `meta`.
"""

from __future__ import annotations

import logging
import os
import time
from typing import Any, Mapping, Sequence

import numpy as np

from fastsegm.evaluation.bootstrap import (DEFAULT_RESAMPLES, DEFAULT_SEED, LEVEL, UNITS, class_means,
                                           percentile_interval, resample_weights, sequence_groups,
                                           weighted_points)
from fastsegm.evaluation.box_iou import check_convention
from fastsegm.evaluation.coco_crosscheck import coco_average_precision
from fastsegm.evaluation.ground_truth import GroundTruth, load_ground_truth
from fastsegm.evaluation.matching import BestMatches, best_matches, true_positives
from fastsegm.evaluation.predictions import Detections, load_predictions
from fastsegm.evaluation.ranking import image_positions, orders
from fastsegm.evaluation.voc_ap import check_ap_convention, points_ap
from fastsegm.provenance import RunMeta

log = logging.getLogger(__name__)

#: The IoU thresholds of the paper's mAP50 and mAP70.
IOU_THRESHOLDS = (0.5, 0.7)
#: The four headline metrics, in the order the paper's tables give them.
METRIC_KEYS = ("mAP50_bbox", "mAP50_segm", "mAP70_bbox", "mAP70_segm")
#: The recall levels of the 11 points of `pr_curves` (the VOC07 levels k / 10, as written to JSON;
#: each convention decides "recall >= t" its own way, see `fastsegm.evaluation.voc_ap`).
PR_RECALLS = tuple(k / 10 for k in range(11))


def resolve_box_convention(ap_convention: str, box_convention: str | None) -> str:
    """The box convention a run uses: the given one, else the AP convention's own ("authors" for
    `authors`, "continuous" otherwise). Raises ValueError for an unknown name, or for `authors`
    with another box convention (their evaluator's box arithmetic is part of it)."""
    check_ap_convention(ap_convention)
    if box_convention is None:
        return "authors" if ap_convention == "authors" else "continuous"
    check_convention(box_convention)
    if ap_convention == "authors" and box_convention != "authors":
        raise ValueError(f"the authors' AP convention computes box IoUs their way (box convention 'authors'); "
                         f"box convention {box_convention!r} cannot go with it")
    return box_convention


def bootstrap_groups(truth: GroundTruth, unit: str) -> np.ndarray | None:
    """None to redraw images; each image's video index to redraw videos. ValueError for an unknown
    unit, or videos asked of a ground truth that names none."""
    if unit not in UNITS:
        raise ValueError(f"bootstrap unit must be one of {UNITS}, got {unit!r}")
    if unit == "image":
        return None
    if truth.sequences is None:
        raise ValueError(f"{truth.source}: its images name no 'sequence', so the bootstrap cannot redraw "
                         "videos; export the ground truth again (`fastsegm export-gt` names the BOP "
                         "scene or HO-3D sequence of each image) or redraw images")
    return sequence_groups(truth.sequences)


def evaluate(gt: GroundTruth | Mapping[str, Any] | str | os.PathLike,
             predictions: Sequence[Any] | str | os.PathLike,
             box_convention: str | None = None,
             meta: RunMeta | Mapping[str, Any] | None = None,
             coco: bool = True, progress: bool = True, ap_convention: str = "devkit",
             bootstrap: int = DEFAULT_RESAMPLES, bootstrap_seed: int = DEFAULT_SEED,
             bootstrap_unit: str = "image") -> dict[str, Any]:
    """Score COCO results against COCO instances ground truth.

    gt: a COCO instances dict or JSON path (segmentations as polygons or RLE), or a GroundTruth
    already loaded (to score many prediction files against one test set). predictions: a COCO
    results list or JSON path (image_id, category_id, bbox `[x, y, w, h]`, score, segmentation RLE).
    box_convention: "continuous", "voc" or "authors" (see `fastsegm.evaluation.box_iou`; default:
    the AP convention's). meta: the run's RunMeta (or a dict of its fields); missing fields are null.
    coco: run the pycocotools cross-check (most of the time on a large test set). progress: show a
    tqdm bar. ap_convention: "devkit", "exact" or "authors" (`fastsegm.evaluation.voc_ap`).
    bootstrap: resamples of the test images for the intervals (0: none). bootstrap_seed: their seed.
    bootstrap_unit: "image" (redraw images) or "sequence" (redraw the videos of the ground truth's
    `sequence` entries, `fastsegm.evaluation.bootstrap`).

    Returns {mAP50_bbox, mAP50_segm, mAP70_bbox, mAP70_segm (percent; mean over the classes that
    have ground truth), per_class {name: {category_id, num_gt, num_detections, AP50_bbox, ...}}
    (AP null for a class without ground truth), pr_curves {recall: PR_RECALLS, AP50_bbox: [11
    interpolated precisions, percent, the mean over the classes with ground truth], ...} (and each
    class's own under per_class.NAME.pr_curves, null without ground truth), num_images, num_gt, num_detections,
    num_classes_with_gt, box_convention, ap_convention, ap ("voc07_11point"), bootstrap {resamples,
    seed, level, unit, units (how many images or videos a resample draws), intervals {mAP50_bbox:
    [low, high], ...}} or None, coco {AP50_bbox, ...} or None,
    meta}. Raises FileNotFoundError / ValueError (naming the entry) for missing or bad input.
    """
    box_convention = resolve_box_convention(ap_convention, box_convention)
    if isinstance(bootstrap, bool) or not isinstance(bootstrap, (int, np.integer)) or bootstrap < 0:
        raise ValueError(f"bootstrap resamples must be an integer >= 0, got {bootstrap!r}")
    if isinstance(bootstrap_seed, bool) or not isinstance(bootstrap_seed, (int, np.integer)) or bootstrap_seed < 0:
        raise ValueError(f"bootstrap seed must be an integer >= 0, got {bootstrap_seed!r}")
    if bootstrap_unit not in UNITS:  # before anything is read
        raise ValueError(f"bootstrap unit must be one of {UNITS}, got {bootstrap_unit!r}")
    run_meta = meta if isinstance(meta, RunMeta) else RunMeta.from_dict(meta or {})
    started = time.perf_counter()
    truth = gt if isinstance(gt, GroundTruth) else load_ground_truth(gt)
    dets = load_predictions(predictions, truth)
    loaded = time.perf_counter()

    authors = ap_convention == "authors"
    if authors and truth.category_ids.min() < 0:
        raise ValueError(f"{truth.source}: category id {int(truth.category_ids.min())} < 0; the authors' "
                         "evaluator indexes classes by label (0, 1, ...), so its convention needs ids >= 0")
    matches = best_matches(truth, dets, box_convention, progress=progress, float32=authors)
    num_images = int(truth.image_ids.size)
    groups = bootstrap_groups(truth, bootstrap_unit) if bootstrap else None
    # Row 0: the test set itself; rows 1..: the bootstrap's resampled test sets.
    weights = np.vstack([np.ones((1, num_images), np.int64),
                         resample_weights(num_images, int(bootstrap), bootstrap_seed, groups)])
    aps, points = class_curves(truth, dets, matches, ap_convention, weights)
    num_gt = _gt_per_image(truth).sum(axis=0)
    per_class: dict[str, dict[str, Any]] = {
        name: {"category_id": int(c), "num_gt": int(num_gt[k]), "num_detections": int((dets.category_id == c).sum())}
        for k, (c, name) in enumerate(zip(truth.category_ids, truth.category_names))}
    metrics: dict[str, Any] = {}
    intervals: dict[str, list[float] | None] = {}
    for name in truth.category_names:
        per_class[name]["pr_curves"] = {}
    for key, table in aps.items():
        for k, name in enumerate(truth.category_names):
            per_class[name][key] = None if np.isnan(table[0, k]) else 100.0 * float(table[0, k])
            per_class[name]["pr_curves"][key] = _percent_points(points[key][k])
        metrics[f"m{key}"] = _mean_ap(table[0], truth, dets, authors)
        intervals[f"m{key}"] = percentile_interval(100.0 * class_means(table[1:]), LEVEL) if bootstrap else None
    matched = time.perf_counter()

    metrics = {key: metrics[key] for key in METRIC_KEYS}
    metrics.update(
        per_class=per_class,
        pr_curves={"recall": list(PR_RECALLS), **{key: mean_curve(points[key]) for key in aps}},
        num_images=num_images,
        num_gt=int(truth.image_id.size),
        num_detections=len(dets),
        num_classes_with_gt=int((num_gt > 0).sum()),
        box_convention=box_convention,
        ap_convention=ap_convention,
        ap="voc07_11point",
        bootstrap={"resamples": int(bootstrap), "seed": int(bootstrap_seed), "level": LEVEL,
                   "unit": bootstrap_unit,
                   "units": num_images if groups is None else int(groups.max()) + 1,
                   "intervals": {key: intervals[key] for key in METRIC_KEYS}} if bootstrap else None,
        coco=coco_average_precision(truth, dets, IOU_THRESHOLDS) if coco else None,
        meta=run_meta.to_dict(),
    )
    log.info("evaluated %d detections on %d images: load %.1f s, VOC07 + bootstrap %.1f s, COCO %.1f s",
             len(dets), num_images, loaded - started, matched - loaded, time.perf_counter() - matched)
    return metrics


def class_aps(truth: GroundTruth, dets: Detections, matches: dict[str, BestMatches], ap_convention: str,
              weights: np.ndarray) -> dict[str, np.ndarray]:
    """The AP (fraction) of every class under every row of image weights, per kind and threshold.

    matches: `best_matches` of the detections. weights: (R, I) how often each test image (in
    ground-truth order) counts in each row; a row of ones is the test set itself. Returns
    {"AP50_bbox": (R, K) float64, ...}, K the classes in category order, NaN where a row has no
    ground truth of the class. The true positives are decided once per kind and threshold (in the
    convention's claim order) and only reweighted per row: see `fastsegm.evaluation.bootstrap`.
    """
    return class_curves(truth, dets, matches, ap_convention, weights)[0]


def class_curves(truth: GroundTruth, dets: Detections, matches: dict[str, BestMatches], ap_convention: str,
                 weights: np.ndarray) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """`class_aps` and, of the first row of weights (the test set itself), each class's 11 points.

    Returns (aps, points): aps as `class_aps`; points {"AP50_bbox": (K, 11) float64 fractions, the
    interpolated precision at each VOC07 recall level, NaN rows for classes without ground truth}.
    The AP of a class is computed from its own 11 points, so the two cannot disagree.
    """
    order = orders(truth, dets, ap_convention)
    ranked_image = image_positions(truth, dets.image_id)[order.rank]
    ranked_category = dets.category_id[order.rank]
    gt_counts = _gt_per_image(truth)
    weighted_gt = np.rint(weights.astype(np.float64) @ gt_counts.astype(np.float64)).astype(np.int64)
    has_gt = gt_counts.sum(axis=0) > 0
    class_rows = [np.flatnonzero(ranked_category == c) for c in truth.category_ids]
    aps, points = {}, {}
    for kind, kind_matches in matches.items():
        for threshold in IOU_THRESHOLDS:
            ranked_tp = true_positives(order.claim, kind_matches, threshold)[order.rank]
            table = np.full((weights.shape[0], truth.category_ids.size), np.nan)
            curve = np.full((truth.category_ids.size, 11), np.nan)
            for k, rows in enumerate(class_rows):
                if has_gt[k]:
                    class_points = weighted_points(ranked_tp[rows], ranked_image[rows], weighted_gt[:, k],
                                                   weights, ap_convention)
                    table[:, k] = points_ap(class_points, ap_convention)
                    curve[k] = class_points[0]
            aps[_ap_key(kind, threshold)] = table
            points[_ap_key(kind, threshold)] = curve
    return aps, points


def mean_curve(points: np.ndarray) -> list[float] | None:
    """The 11 points (percent) averaged over the classes with ground truth (rows not NaN), or None
    when no class has any. Its mean is the mAP, up to the last bits (the mAP averages the APs)."""
    valid = points[~np.isnan(points).any(axis=1)]
    return None if valid.shape[0] == 0 else [100.0 * float(p) for p in valid.mean(axis=0)]


def _percent_points(row: np.ndarray) -> list[float] | None:
    return None if np.isnan(row).any() else [100.0 * float(p) for p in row]


def _ap_key(kind: str, threshold: float) -> str:
    return f"AP{round(100 * threshold)}_{kind}"


def _gt_per_image(truth: GroundTruth) -> np.ndarray:
    """(I, K) ground-truth instances of each class (column, in category order) in each image."""
    image = image_positions(truth, truth.image_id)
    column = np.searchsorted(truth.category_ids, truth.category_id)
    size = truth.image_ids.size * truth.category_ids.size
    flat = np.bincount(image * truth.category_ids.size + column, minlength=size)
    return flat.reshape(truth.image_ids.size, truth.category_ids.size)


def _mean_ap(aps: np.ndarray, truth: GroundTruth, dets: Detections, authors: bool) -> float:
    """The mAP (percent) of one row of per-class APs (fractions, NaN = no ground truth).

    The authors' evaluator averages with np.nanmean over an array indexed by class label, of length
    1 + the largest label in the ground truth or the detections, NaN wherever a label has no AP;
    that layout is rebuilt here (labels = category ids), since np.nanmean's pairwise sum rounds by
    position. The other conventions average the classes that have ground truth.
    """
    if not authors:
        return float(np.mean([100.0 * a for a in aps if not np.isnan(a)]))
    largest = int(max(truth.category_id.max(), dets.category_id.max(initial=0)))
    layout = np.full(largest + 1, np.nan)
    for k, c in enumerate(truth.category_ids):
        if c <= largest:
            layout[c] = aps[k]
    return 100.0 * float(np.nanmean(layout))
