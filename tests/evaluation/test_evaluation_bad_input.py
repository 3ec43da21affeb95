"""Bad ground truth or predictions: one clear error naming the entry and the problem."""

from __future__ import annotations

import copy
import json

import pytest

from evaluation_cases import box_mask, det, make_gt, rle
from fastsegm.evaluation import evaluate

A = [0, 0, 10, 10]


@pytest.fixture
def gt():
    return make_gt([(1, 1, A), (2, 2, A)], image_ids=(1, 2))


def good_preds():
    return [det(1, 1, A, 0.9), det(2, 2, A, 0.8), det(2, 1, A, 0.7)]


def fails(gt, preds, match):
    with pytest.raises(ValueError, match=match):
        evaluate(gt, preds, coco=False, progress=False)


def broken(index, **changes):
    preds = good_preds()
    preds[index].update(changes)
    return preds


def test_prediction_for_an_unknown_image(gt):
    fails(gt, broken(1, image_id=99), r"predictions\[1\] \(image_id 99, category_id 2\): unknown image_id")


def test_prediction_of_an_unknown_category(gt):
    fails(gt, broken(2, category_id=7), r"predictions\[2\] \(image_id 2, category_id 7\): unknown category_id")


def test_malformed_rle_counts_of_the_wrong_length(gt):
    preds = good_preds()
    preds[1]["segmentation"]["counts"] = rle(box_mask(40, 49, A))["counts"]   # one column short
    fails(gt, preds, r"predictions\[1\] .*malformed segmentation RLE: its runs cover 1960 pixels")
    preds[1]["segmentation"]["counts"] = preds[1]["segmentation"]["counts"][:-1] + "a"
    fails(gt, preds, r"predictions\[1\] .*malformed segmentation RLE: it ends in the middle")
    preds = good_preds()
    preds[0]["segmentation"]["counts"] = [5, 10, 20]           # uncompressed, sums to 35
    fails(gt, preds, r"predictions\[0\] .*cover 35 pixels, but the image has height \* width = 2000")


def test_malformed_rle_size_mismatch_with_the_image(gt):
    preds = good_preds()
    preds[2]["segmentation"]["size"] = [50, 40]                # width and height swapped
    fails(gt, preds, r"predictions\[2\] .*size \[50, 40\] does not match .*\[40, 50\]")


def test_segmentation_that_is_not_an_rle(gt):
    fails(gt, broken(0, segmentation=[[0, 0, 5, 0, 5, 5]]), r"predictions\[0\] .*must be an RLE dict")
    fails(gt, broken(0, segmentation={"counts": 3, "size": [40, 50]}), r"predictions\[0\] .*string or a list")


def test_box_with_negative_size(gt):
    fails(gt, broken(1, bbox=[5, 5, -2, 4]), r"predictions\[1\] .*negative size \(w = -2")
    fails(gt, broken(0, bbox=[5, 5, 4]), r"predictions\[0\] .*list \[x, y, w, h\] of 4 numbers")


def test_missing_keys(gt):
    preds = good_preds()
    del preds[2]["score"], preds[2]["bbox"]
    fails(gt, preds, r"predictions\[2\] \(image_id 2, category_id 1\): missing key\(s\) \['bbox', 'score'\]")


@pytest.mark.parametrize("score", [float("nan"), float("inf"), "0.5", None])
def test_score_that_is_not_a_finite_number(gt, score):
    fails(gt, broken(1, score=score), r"predictions\[1\] .*score must be a finite number")


def test_predictions_file_that_is_not_a_list(gt, tmp_path):
    path = tmp_path / "pred.json"
    path.write_text(json.dumps({"annotations": []}))
    fails(gt, path, "pred.json: expected a list of COCO results entries")
    path.write_text("[{\"image_id\": 1,")
    fails(gt, path, r"pred.json: malformed JSON at line 1")
    with pytest.raises(FileNotFoundError, match="missing.json"):
        evaluate(gt, tmp_path / "missing.json", progress=False)


def test_ground_truth_errors_name_the_entry(gt, tmp_path):
    bad = copy.deepcopy(gt)
    bad["annotations"][1]["category_id"] = 9
    fails(bad, [], r"annotations\[1\] \(image_id 2, category_id 9\): unknown category_id")
    bad = copy.deepcopy(gt)
    bad["annotations"][0]["image_id"] = 5
    fails(bad, [], r"annotations\[0\] \(image_id 5, category_id 1\): unknown image_id")
    bad = copy.deepcopy(gt)
    bad["annotations"][0]["bbox"] = [0, 0, 3, -1]
    fails(bad, [], r"annotations\[0\] .*negative size")
    bad = copy.deepcopy(gt)
    bad["annotations"][1]["segmentation"]["counts"] += "1"
    fails(bad, [], r"annotations\[1\] .*malformed segmentation RLE")
    bad = copy.deepcopy(gt)
    bad["images"].append(dict(bad["images"][0]))
    fails(bad, [], r"images\[2\]: duplicate image id 1")
    bad = copy.deepcopy(gt)
    bad["annotations"] = []
    fails(bad, [], "no annotations")
    bad = copy.deepcopy(gt)
    del bad["images"][0]["height"]
    fails(bad, [], r"images\[0\]: missing key\(s\) \['height'\]")
    bad = copy.deepcopy(gt)
    bad["annotations"][0]["segmentation"] = [[1, 1, 4, 1]]   # two points: not a polygon
    fails(bad, [], r"annotations\[0\] .*polygon must be a flat list of >= 3")
    path = tmp_path / "gt.json"
    path.write_text(json.dumps({"images": []}))
    fails(path, [], "gt.json: 'annotations' must be a list")


def test_polygon_and_uncompressed_ground_truth_are_accepted(gt):
    converted = copy.deepcopy(gt)
    converted["annotations"][0]["segmentation"] = [[0, 0, 10, 0, 10, 10, 0, 10]]
    converted["annotations"][1]["segmentation"] = {
        "size": [40, 50], "counts": [0] + [10, 30] * 9 + [10, 30 + 40 * 40]}   # rows 0-9 of columns 0-9
    metrics = evaluate(converted, good_preds(), coco=False, progress=False)
    assert metrics["num_gt"] == 2 and metrics["mAP50_segm"] > 0


def test_unknown_box_convention(gt):
    with pytest.raises(ValueError, match="unknown box convention 'pixels'"):
        evaluate(gt, good_preds(), box_convention="pixels", progress=False)
