"""The AP conventions against independent transcriptions of the evaluators they follow.

`authors`: a plain transcription of the authors' chainercv-derived evaluator (per image and class
`argsort()[::-1]`, greedy matching on float32 IoUs with +1 twice, per class `argsort()[::-1]` again,
11-point AP at np.arange's thresholds accumulated one by one, np.nanmean by label), which
`fastsegm evaluate --ap-convention authors` must reproduce bit for bit. `devkit` (the default):
a devkit-style per-class loop (py-faster-rcnn's voc_eval shape, the MATLAB devkit's stable sort and
`>=`), to 1e-9. Random data with many tied scores and class ground-truth counts that are multiples
of 5 and 10.
"""

from __future__ import annotations

import json
from collections import defaultdict

import numpy as np
import pytest
from pycocotools import mask as mask_utils

from evaluation_cases import TIED_HEIGHT, TIED_WIDTH, tied_case
from fastsegm.cli import main
from fastsegm.evaluation import evaluate

H, W = TIED_HEIGHT, TIED_WIDTH
# pycocotools' mask.decode (used by the transcriptions only) warns under numpy 2.
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")
random_case = tied_case


# --- The authors' evaluator, transcribed (numpy stands in for their torch BoxList, in float32) ---

def authors_boxlist_iou(a, b):
    area_a = (a[:, 2] - a[:, 0] + 1) * (a[:, 3] - a[:, 1] + 1)
    area_b = (b[:, 2] - b[:, 0] + 1) * (b[:, 3] - b[:, 1] + 1)
    lt = np.maximum(a[:, None, :2], b[:, :2])
    rb = np.minimum(a[:, None, 2:], b[:, 2:])
    wh = np.clip(rb - lt + 1, 0, None)
    inter = wh[:, :, 0] * wh[:, :, 1]
    return inter / (area_a[:, None] + area_b - inter)


def authors_mask_iou(mask_a, mask_b):
    iou = np.empty((len(mask_a), len(mask_b)), dtype=np.float32)
    for n, m_a in enumerate(mask_a):
        for k, m_b in enumerate(mask_b):
            with np.errstate(invalid="ignore"):
                iou[n, k] = np.bitwise_and(m_a, m_b).sum() / np.bitwise_or(m_a, m_b).sum()
    return iou


def authors_prec_rec(gts, dets, n_images, kind, iou_thresh):
    n_pos, score, match = defaultdict(int), defaultdict(list), defaultdict(list)
    for image in range(1, n_images + 1):
        mine = [d for d in dets if d[0] == image]
        pred_label = np.array([d[1] for d in mine], dtype=np.int64)
        pred_score = np.array([d[4] for d in mine], dtype=np.float32)
        pred_bbox = np.array([d[2] for d in mine], dtype=np.float32).reshape(-1, 4)
        pred_masks = np.array([d[3] for d in mine], dtype=np.uint8).reshape(-1, H, W)
        theirs = [g for g in gts if g[0] == image]
        gt_label = np.array([g[1] for g in theirs], dtype=np.int64)
        gt_bbox = np.array([g[2] for g in theirs], dtype=np.float32).reshape(-1, 4)
        gt_masks = np.array([g[3] for g in theirs], dtype=np.uint8).reshape(-1, H, W)
        for l in np.unique(np.concatenate((pred_label, gt_label)).astype(int)):
            pred_mask_l = pred_label == l
            pred_bbox_l, pred_masks_l = pred_bbox[pred_mask_l], pred_masks[pred_mask_l]
            pred_score_l = pred_score[pred_mask_l]
            order = pred_score_l.argsort()[::-1]
            pred_bbox_l, pred_masks_l, pred_score_l = pred_bbox_l[order], pred_masks_l[order], pred_score_l[order]
            gt_keep_l = gt_label == l
            gt_bbox_l, gt_masks_l = gt_bbox[gt_keep_l], gt_masks[gt_keep_l]
            n_pos[l] += gt_keep_l.sum()
            score[l].extend(pred_score_l)
            if len(pred_bbox_l) == 0:
                continue
            if len(gt_bbox_l) == 0:
                match[l].extend((0,) * pred_bbox_l.shape[0])
                continue
            if kind == "bbox":
                pred_bbox_l = pred_bbox_l.copy()
                pred_bbox_l[:, 2:] += 1
                gt_bbox_l = gt_bbox_l.copy()
                gt_bbox_l[:, 2:] += 1
                iou = authors_boxlist_iou(pred_bbox_l, gt_bbox_l)
            else:
                iou = authors_mask_iou(pred_masks_l, gt_masks_l)
            gt_index = iou.argmax(axis=1)
            gt_index[iou.max(axis=1) < iou_thresh] = -1
            selec = np.zeros(gt_bbox_l.shape[0], dtype=bool)
            for gt_idx in gt_index:
                if gt_idx >= 0:
                    match[l].append(0 if selec[gt_idx] else 1)
                    selec[gt_idx] = True
                else:
                    match[l].append(0)
    n_fg_class = max(n_pos.keys()) + 1
    prec, rec = [None] * n_fg_class, [None] * n_fg_class
    for l in n_pos.keys():
        score_l = np.array(score[l])
        match_l = np.array(match[l], dtype=np.int8)
        order = score_l.argsort()[::-1]
        match_l = match_l[order]
        tp = np.cumsum(match_l == 1)
        fp = np.cumsum(match_l == 0)
        with np.errstate(invalid="ignore"):
            prec[l] = tp / (fp + tp)
        if n_pos[l] > 0:
            rec[l] = tp / n_pos[l]
    return prec, rec


def authors_ap(prec, rec):
    ap = np.empty(len(prec))
    for l in range(len(prec)):
        if prec[l] is None or rec[l] is None:
            ap[l] = np.nan
            continue
        ap[l] = 0
        for t in np.arange(0.0, 1.1, 0.1):
            if np.sum(rec[l] >= t) == 0:
                p = 0
            else:
                p = np.max(np.nan_to_num(prec[l])[rec[l] >= t])
            ap[l] += p / 11
    return ap


@pytest.mark.parametrize("seed, gt_counts", [(0, (10, 5, 20, 0)), (1, (5, 15, 10, 0)), (2, (20, 10, 5, 0))])
def test_authors_convention_is_their_evaluator_bit_for_bit(seed, gt_counts):
    gt, preds, gts, dets = random_case(seed, gt_counts)
    metrics = evaluate(gt, preds, ap_convention="authors", coco=False, progress=False, bootstrap=0)
    assert metrics["ap_convention"] == "authors" and metrics["box_convention"] == "authors"
    for kind in ("bbox", "segm"):
        for threshold, name in ((0.5, "50"), (0.7, "70")):
            ap = authors_ap(*authors_prec_rec(gts, dets, len(gt["images"]), kind, threshold))
            assert metrics[f"mAP{name}_{kind}"] == 100 * np.nanmean(ap), (kind, threshold)
            for label in range(1, len(gt_counts) + 1):
                got = metrics["per_class"][f"class{label}"][f"AP{name}_{kind}"]
                assert (got is None and np.isnan(ap[label])) or got == 100 * ap[label], (kind, threshold, label)


def test_the_random_cases_exercise_what_sets_the_authors_apart():
    """Tie order and thresholds matter on these cases: the devkit's stable order or the exact
    thresholds give other numbers, so the bit-for-bit test above could not pass by accident."""
    differs = {"tie order": False, "thresholds": False}
    for seed, counts in ((0, (10, 5, 20, 0)), (1, (5, 15, 10, 0)), (2, (20, 10, 5, 0))):
        gt, preds, _, _ = random_case(seed, counts)
        authors = evaluate(gt, preds, ap_convention="authors", coco=False, progress=False, bootstrap=0)
        devkit = evaluate(gt, preds, box_convention="authors", coco=False, progress=False, bootstrap=0)
        exact = evaluate(gt, preds, box_convention="authors", ap_convention="exact", coco=False,
                         progress=False, bootstrap=0)
        keys = [k for k in authors if k.startswith("mAP")]
        differs["tie order"] |= any(abs(authors[k] - devkit[k]) > 1e-6 for k in keys)
        differs["thresholds"] |= any(abs(exact[k] - devkit[k]) > 1e-6 for k in keys)
    assert differs == {"tie order": True, "thresholds": True}


def test_authors_convention_takes_only_its_own_box_arithmetic():
    gt, preds, _, _ = random_case(0)
    with pytest.raises(ValueError, match="box convention 'continuous' cannot go with it"):
        evaluate(gt, preds, ap_convention="authors", box_convention="continuous", coco=False, progress=False)
    gt["categories"].append({"id": -1, "name": "minus"})
    with pytest.raises(ValueError, match="category id -1 < 0"):
        evaluate(gt, preds, ap_convention="authors", coco=False, progress=False)


# --- A devkit-style evaluator (per class, loop over ranked detections) ---

def devkit_box_iou(a, b):
    ax2, ay2, bx2, by2 = a[0] + a[2], a[1] + a[3], b[0] + b[2], b[1] + b[3]
    iw = max(min(ax2, bx2) - max(a[0], b[0]), 0.0)
    ih = max(min(ay2, by2) - max(a[1], b[1]), 0.0)
    inter = iw * ih
    union = a[2] * a[3] + b[2] * b[3] - inter
    return inter / union if union > 0 else 0.0


def devkit_mask_iou(a, b):
    ma, mb = mask_utils.decode(a).astype(bool), mask_utils.decode(b).astype(bool)
    union = np.logical_or(ma, mb).sum()
    return np.logical_and(ma, mb).sum() / union if union else 0.0


def devkit_voc_ap(rec, prec):
    ap = 0.0
    for t in np.arange(0.0, 1.1, 0.1):
        p = 0 if np.sum(rec >= t) == 0 else np.max(prec[rec >= t])
        ap = ap + p / 11.0
    return ap


def devkit_map(gt, preds, kind, threshold):
    aps = {}
    for category in sorted({a["category_id"] for a in gt["annotations"]}):
        class_recs = defaultdict(list)
        for a in gt["annotations"]:
            if a["category_id"] == category:
                class_recs[a["image_id"]].append(a)
        npos = sum(len(v) for v in class_recs.values())
        mine = [p for p in preds if p["category_id"] == category]
        sorted_ind = np.argsort(-np.array([p["score"] for p in mine]), kind="stable")
        taken = {image: [False] * len(v) for image, v in class_recs.items()}
        tp, fp = np.zeros(len(mine)), np.zeros(len(mine))
        for d, j in enumerate(sorted_ind):
            p = mine[j]
            ovmax, jmax = -np.inf, -1
            for k, g in enumerate(class_recs.get(p["image_id"], [])):
                ov = (devkit_box_iou(p["bbox"], g["bbox"]) if kind == "bbox"
                      else devkit_mask_iou(p["segmentation"], g["segmentation"]))
                if ov > ovmax:
                    ovmax, jmax = ov, k
            if ovmax >= threshold and not taken[p["image_id"]][jmax]:
                tp[d] = 1
                taken[p["image_id"]][jmax] = True
            else:
                fp[d] = 1
        tp, fp = np.cumsum(tp), np.cumsum(fp)
        rec = tp / float(npos)
        prec = tp / np.maximum(tp + fp, np.finfo(np.float64).eps)
        aps[category] = 100 * devkit_voc_ap(rec, prec)
    return float(np.mean(list(aps.values()))), aps


@pytest.mark.parametrize("seed", [0, 3])
def test_default_fastsegm_evaluate_agrees_with_a_devkit_style_evaluator(tmp_path, seed):
    gt, preds, _, _ = random_case(seed, gt_counts=(10, 5, 15, 0), tie_levels=5)
    (tmp_path / "gt.json").write_text(json.dumps(gt))
    (tmp_path / "pred.json").write_text(json.dumps(preds))
    out = tmp_path / "metrics.json"
    assert main(["-q", "evaluate", "--gt", str(tmp_path / "gt.json"), "--pred", str(tmp_path / "pred.json"),
                 "--out", str(out), "--no-coco", "--bootstrap", "0"]) == 0
    metrics = json.loads(out.read_text())
    assert (metrics["ap_convention"], metrics["box_convention"]) == ("devkit", "continuous")
    for kind in ("bbox", "segm"):
        for threshold, name in ((0.5, "50"), (0.7, "70")):
            expected, per_class = devkit_map(gt, preds, kind, threshold)
            assert metrics[f"mAP{name}_{kind}"] == pytest.approx(expected, abs=1e-9), (kind, threshold)
            for category, ap in per_class.items():
                got = metrics["per_class"][f"class{category}"][f"AP{name}_{kind}"]
                assert got == pytest.approx(ap, abs=1e-9)
