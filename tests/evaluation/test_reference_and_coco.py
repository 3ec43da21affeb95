"""The fast path against a slow, obvious implementation of the VOC07 rules (docs/evaluation.md), and the pycocotools check."""

from __future__ import annotations

import contextlib
import io
from fractions import Fraction

import numpy as np
import pytest
from pycocotools import mask as mask_utils

from evaluation_cases import box_mask, det, make_gt, rle
from fastsegm.evaluation import evaluate

H, W = 40, 50
# pycocotools' mask.decode (used by the slow reference only) warns under numpy 2.
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def random_case(seed: int = 0):
    """A few images with 1-3 instances each, jittered and duplicated hits, strays, tied scores,
    and masks that differ from their boxes."""
    rng = np.random.default_rng(seed)
    annotations, preds = [], []
    for image_id in range(1, 7):
        for _ in range(rng.integers(0, 4)):
            x, y = rng.integers(0, 30), rng.integers(0, 20)
            box = [int(x), int(y), int(x + rng.integers(6, 20)), int(y + rng.integers(6, 20))]
            category = int(rng.integers(1, 4))
            annotations.append((image_id, category, box))
            for _ in range(rng.integers(0, 4)):
                jitter = rng.integers(-2, 3, size=4)
                moved = [max(0, box[0] + jitter[0]), max(0, box[1] + jitter[1]),
                         min(W, box[2] + jitter[2]), min(H, box[3] + jitter[3])]
                moved[2], moved[3] = max(moved[2], moved[0] + 1), max(moved[3], moved[1] + 1)
                mask = box_mask(H, W, moved) ^ (rng.random((H, W)) < 0.004)
                entry = det(image_id, category, np.add(moved, rng.random(4) * 0.5).tolist(),
                            round(float(rng.random()), 1))
                entry["segmentation"] = rle(mask)
                preds.append(entry)
        for _ in range(rng.integers(0, 3)):
            x, y = rng.integers(0, 40), rng.integers(0, 30)
            preds.append(det(image_id, int(rng.integers(1, 4)), [x, y, x + 8, y + 8],
                             round(float(rng.random()), 1)))
    return make_gt(annotations, image_ids=range(1, 8), height=H, width=W), preds


def box_iou_plain(a, b, offset):
    ax1, ay1, aw, ah = a
    bx1, by1, bw, bh = b
    ax2, ay2, bx2, by2 = ax1 + aw + offset, ay1 + ah + offset, bx1 + bw + offset, by1 + bh + offset
    iw = max(0.0, min(ax2, bx2) - max(ax1, bx1))
    ih = max(0.0, min(ay2, by2) - max(ay1, by1))
    inter = iw * ih
    union = (ax2 - ax1) * (ay2 - ay1) + (bx2 - bx1) * (by2 - by1) - inter
    return inter / union if union > 0 else 0.0


def mask_iou_plain(a, b):
    ma, mb = mask_utils.decode(a).astype(bool), mask_utils.decode(b).astype(bool)
    union = np.logical_or(ma, mb).sum()
    return np.logical_and(ma, mb).sum() / union if union else 0.0


def reference_map(gt, preds, kind, threshold, offset):
    aps = []
    for category in sorted({a["category_id"] for a in gt["annotations"]}):
        instances = [a for a in gt["annotations"] if a["category_id"] == category]
        ranked = sorted((p for p in preds if p["category_id"] == category),
                        key=lambda p: -p["score"])   # sorted() is stable
        taken, tp, flags = set(), 0, []
        for p in ranked:
            best, best_iou = None, -1.0
            for k, g in enumerate(instances):
                if g["image_id"] != p["image_id"]:
                    continue
                iou = (box_iou_plain(p["bbox"], g["bbox"], offset) if kind == "bbox"
                       else mask_iou_plain(p["segmentation"], g["segmentation"]))
                if iou > best_iou:
                    best, best_iou = k, iou
            hit = best is not None and best_iou >= threshold and best not in taken
            if hit:
                taken.add(best)
            tp += hit
            flags.append(tp)
        precisions = [Fraction(t, i + 1) for i, t in enumerate(flags)]
        recalls = [Fraction(t, len(instances)) for t in flags]
        ap = sum(max([p for p, r in zip(precisions, recalls) if r >= Fraction(k, 10)], default=0)
                 for k in range(11)) / 11
        aps.append(float(ap))
    return 100 * float(np.mean(aps))


@pytest.mark.parametrize("convention, offset", [("continuous", 0), ("voc", 1), ("authors", 2)])
def test_fast_path_matches_the_reference(convention, offset):
    # The reference decides recall >= k/10 in fractions: the exact convention (the devkit one is
    # checked against a devkit-style evaluator in test_ap_conventions.py).
    gt, preds = random_case()
    metrics = evaluate(gt, preds, box_convention=convention, ap_convention="exact", coco=False, progress=False)
    for kind in ("bbox", "segm"):
        for threshold, name in ((0.5, "50"), (0.7, "70")):
            expected = reference_map(gt, preds, kind, threshold, offset)
            assert metrics[f"mAP{name}_{kind}"] == pytest.approx(expected, abs=1e-9), (kind, threshold)


def test_coco_crosscheck_agrees_with_voc_on_perfect_detections():
    boxes = [(1, 1, [0, 0, 10, 10]), (1, 2, [20, 20, 30, 30]), (2, 1, [5, 5, 25, 15]),
             (3, 3, [1, 2, 30, 38])]
    gt = make_gt(boxes, image_ids=(1, 2, 3, 4))
    preds = [det(image_id, category, box, 0.9) for image_id, category, box in boxes]
    metrics = evaluate(gt, preds, progress=False)
    for key in ("AP50_bbox", "AP50_segm", "AP70_bbox", "AP70_segm"):
        assert metrics["m" + key] == pytest.approx(100.0)
        assert metrics["coco"][key] == pytest.approx(100.0)


def test_coco_crosscheck_equals_a_plain_cocoeval_run():
    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval

    gt, preds = random_case(seed=3)
    metrics = evaluate(gt, preds, progress=False)
    for iou_type in ("bbox", "segm"):
        with contextlib.redirect_stdout(io.StringIO()):
            coco_gt = COCO()
            coco_gt.dataset = gt
            coco_gt.createIndex()
            coco_eval = COCOeval(coco_gt, coco_gt.loadRes([dict(p) for p in preds]), iou_type)
            coco_eval.evaluate()
            coco_eval.accumulate()
            coco_eval.summarize()
        # stats[1] = AP at IoU 0.5, all areas, 100 detections.
        assert metrics["coco"][f"AP50_{iou_type}"] == pytest.approx(100 * coco_eval.stats[1], abs=1e-9)
    assert 0.0 < metrics["coco"]["AP70_segm"] <= metrics["coco"]["AP50_segm"]
