"""`evaluate` end to end on hand-built cases whose AP is known by hand (the rules of docs/evaluation.md)."""

from __future__ import annotations

import pytest

from evaluation_cases import det, make_gt
from fastsegm.evaluation import evaluate

A, B = [0, 0, 10, 10], [20, 20, 30, 30]   # two ground-truth boxes, 40 x 50 images
FAR = [35, 0, 45, 8]                      # overlaps neither


def run(gt, preds, **kwargs):
    return evaluate(gt, preds, progress=False, coco=kwargs.pop("coco", False), **kwargs)


def test_duplicate_is_a_false_positive_and_missing_class_scores_zero():
    gt = make_gt([(1, 1, A), (1, 1, B), (1, 2, FAR)])
    preds = [det(1, 1, A, 0.9), det(1, 1, A, 0.8), det(1, 1, B, 0.7)]
    metrics = run(gt, preds)
    duplicate_ap = 100 * (6 + 5 * 2 / 3) / 11      # TP, FP, TP with 2 instances
    mug, banana = metrics["per_class"]["mug"], metrics["per_class"]["banana"]
    for key in ("AP50_bbox", "AP50_segm", "AP70_bbox", "AP70_segm"):
        assert mug[key] == pytest.approx(duplicate_ap)
        assert banana[key] == 0.0                   # has ground truth, no detection
        assert metrics["m" + key] == pytest.approx(duplicate_ap / 2)
    assert (mug["num_gt"], mug["num_detections"], banana["num_detections"]) == (2, 3, 0)
    assert (metrics["num_images"], metrics["num_gt"], metrics["num_detections"]) == (1, 3, 3)
    assert metrics["num_classes_with_gt"] == 2


def test_class_without_ground_truth_is_left_out_of_the_mean():
    gt = make_gt([(1, 1, A)])
    metrics = run(gt, [det(1, 1, A, 0.9), det(1, 3, B, 0.95)])   # a "drill" nobody annotated
    assert metrics["per_class"]["drill"]["AP50_bbox"] is None
    assert metrics["per_class"]["drill"]["num_detections"] == 1
    assert metrics["per_class"]["banana"]["AP50_bbox"] is None    # no GT, no detection
    assert metrics["mAP50_bbox"] == pytest.approx(100.0)
    assert metrics["num_classes_with_gt"] == 1


def test_score_ties_keep_the_file_order():
    gt = make_gt([(1, 1, A)])
    miss_first = run(gt, [det(1, 1, FAR, 0.5), det(1, 1, A, 0.5)])
    hit_first = run(gt, [det(1, 1, A, 0.5), det(1, 1, FAR, 0.5)])
    assert miss_first["mAP50_bbox"] == pytest.approx(50.0)        # precision 0 then 1/2 at recall 1
    assert hit_first["mAP50_bbox"] == pytest.approx(100.0)


def test_iou_exactly_at_the_threshold_counts():
    gt = make_gt([(1, 1, A)])
    half = run(gt, [det(1, 1, [0, 0, 10, 5], 0.9)])               # IoU = 50 / 100
    assert (half["mAP50_bbox"], half["mAP70_bbox"]) == (pytest.approx(100.0), 0.0)
    assert (half["mAP50_segm"], half["mAP70_segm"]) == (pytest.approx(100.0), 0.0)
    seventy = run(gt, [det(1, 1, [0, 0, 10, 7], 0.9)])            # IoU = 70 / 100
    assert seventy["mAP70_bbox"] == pytest.approx(100.0)
    assert seventy["mAP70_segm"] == pytest.approx(100.0)
    below = run(gt, [det(1, 1, [0, 0, 10, 4.99], 0.9, mask_box=[0, 0, 10, 4])])
    assert (below["mAP50_bbox"], below["mAP50_segm"]) == (0.0, 0.0)


def test_empty_predictions_score_zero():
    gt = make_gt([(1, 1, A), (1, 2, B)])
    metrics = run(gt, [], coco=True)
    assert all(metrics[key] == 0.0 for key in ("mAP50_bbox", "mAP50_segm", "mAP70_bbox", "mAP70_segm"))
    assert metrics["num_detections"] == 0
    assert set(metrics["coco"].values()) == {0.0}


def test_detections_on_an_image_without_ground_truth_are_false_positives():
    gt = make_gt([(1, 1, A)], image_ids=(1, 2))
    metrics = run(gt, [det(2, 1, A, 0.9), det(1, 1, A, 0.6)])
    assert metrics["mAP50_bbox"] == pytest.approx(50.0)
    assert metrics["num_images"] == 2
    # The same box in the other image is no match: matching never crosses images.
    assert run(gt, [det(2, 1, A, 0.9)])["mAP50_bbox"] == 0.0


def test_each_detection_goes_to_its_highest_iou_instance_even_if_taken():
    # Two overlapping instances; the second detection's best instance (the first) is taken, so it
    # is a false positive although it overlaps the second instance by IoU 0.6 (VOC rule).
    left, right = [0, 0, 10, 10], [4, 0, 14, 10]
    gt = make_gt([(1, 1, left), (1, 1, right)])
    preds = [det(1, 1, left, 0.9), det(1, 1, [1, 0, 11, 10], 0.8)]
    # IoU of the second with left: 9/11, with right: 7/13: best = left (taken) -> FP.
    assert run(gt, preds)["per_class"]["mug"]["AP50_bbox"] == pytest.approx(100 * 6 / 11)


def test_masks_are_compared_as_full_image_masks():
    gt = make_gt([(1, 1, A)])
    # Same box, but the mask lies elsewhere in the image: box TP, mask FP.
    moved = run(gt, [det(1, 1, A, 0.9, mask_box=[30, 20, 40, 30])])
    assert (moved["mAP50_bbox"], moved["mAP50_segm"]) == (pytest.approx(100.0), 0.0)
    # Same box, mask covering 6 of its 10 rows: mask IoU 0.6, a hit at 0.5 only.
    partial = run(gt, [det(1, 1, A, 0.9, mask_box=[0, 0, 10, 6])])
    assert partial["mAP50_segm"] == pytest.approx(100.0) and partial["mAP70_segm"] == 0.0
    assert partial["mAP70_bbox"] == pytest.approx(100.0)


def test_the_box_convention_changes_the_decision_and_is_recorded():
    gt = make_gt([(1, 1, A)])
    # Box [0, 0, 10, 4.8] against [0, 0, 10, 10]: continuous 48/100 (miss at 0.5),
    # voc 5.8 * 11 / 121 = 0.527 (hit), authors 6.8 * 12 / 144 = 0.567 (hit).
    preds = [det(1, 1, [0, 0, 10, 4.8], 0.9, mask_box=[0, 0, 10, 5])]
    results = {c: run(gt, preds, box_convention=c) for c in ("continuous", "voc", "authors")}
    assert [results[c]["mAP50_bbox"] for c in results] == [0.0, pytest.approx(100.0), pytest.approx(100.0)]
    assert {results[c]["box_convention"] for c in results} == set(results)
    # Masks do not depend on the box convention.
    assert [results[c]["mAP50_segm"] for c in results] == [pytest.approx(100.0)] * 3
    # [0, 0, 10, 6.9] at 0.7: continuous 0.69 (miss), voc 7.9 / 11 = 0.718 (hit).
    near = [det(1, 1, [0, 0, 10, 6.9], 0.9)]
    assert run(gt, near)["mAP70_bbox"] == 0.0
    assert run(gt, near, box_convention="voc")["mAP70_bbox"] == pytest.approx(100.0)


def test_meta_is_stored_with_nulls_where_unknown():
    gt = make_gt([(1, 1, A)])
    metrics = run(gt, [det(1, 1, A, 0.9)], meta={"method": "ours", "trial": 0})
    assert metrics["meta"]["method"] == "ours" and metrics["meta"]["trial"] == 0
    assert metrics["meta"]["n_B"] is None and set(metrics["meta"]) >= {"run", "dataset", "shuffle"}
    with pytest.raises(ValueError, match="unknown meta fields"):
        run(gt, [], meta={"colour": "red"})


def test_more_than_255_instances_load_with_their_mask_areas():
    # pycocotools' mask.area fails on more than 255 masks under numpy 2; areas come from our decoder.
    from fastsegm.evaluation.ground_truth import load_ground_truth

    boxes = [(image_id, 1 + k % 3, [k % 7, k % 5, k % 7 + 3 + k % 4, k % 5 + 2])
             for image_id in range(1, 31) for k in range(10)]
    truth = load_ground_truth(make_gt(boxes, image_ids=range(1, 31)))
    assert truth.areas.tolist() == [float((b[2] - b[0]) * (b[3] - b[1])) for _, _, b in boxes]
    metrics = run(make_gt(boxes, image_ids=range(1, 31)), [det(i, c, b, 0.5) for i, c, b in boxes])
    assert metrics["num_gt"] == 300 and metrics["mAP70_segm"] == pytest.approx(100.0)
