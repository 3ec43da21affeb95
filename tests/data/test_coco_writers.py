"""COCO writers: ground truth of a split (ids = line numbers) and predictions as COCO results."""

import json

import numpy as np
import pytest
import torch
from pycocotools import mask as mask_utils

from fastsegm.data import export_gt, load_manifest, open_split, prediction_records, write_predictions


def test_export_gt_ids_boxes_rle_area_and_categories(bop_root, tmp_path, writers):
    # Line 2 has no visible instance: a test image without objects is still listed.
    writers.write_bop_scene(bop_root / "test" / "000049", {1: [(1, None)]})
    split = writers.write_lines(tmp_path / "test.txt", ["000048 000003", "000049 000001",
                                                        "000048 000001"])
    counts = export_gt("ycbv", bop_root, split, tmp_path / "gt.json", progress=False)
    gt = json.loads((tmp_path / "gt.json").read_text())
    assert counts == {"images": 3, "annotations": 4, "skipped_instances": 3}
    assert [(i["id"], i["file_name"], i["width"], i["height"]) for i in gt["images"]] == [
        (1, "000048 000003", 32, 24), (2, "000049 000001", 32, 24), (3, "000048 000001", 32, 24)]
    assert gt["categories"] == load_manifest("ycbv").categories() and len(gt["categories"]) == 21
    dataset = open_split("ycbv", bop_root, split)
    annotations = iter(gt["annotations"])
    for index in range(3):
        sample = dataset[index]
        for box, label, mask in zip(sample.boxes, sample.labels, sample.masks):
            ann = next(annotations)
            assert ann["image_id"] == index + 1 and ann["category_id"] == label
            x1, y1, x2, y2 = box
            assert ann["bbox"] == [x1, y1, x2 - x1, y2 - y1]
            assert isinstance(ann["segmentation"]["counts"], str)
            np.testing.assert_array_equal(mask_utils.decode(ann["segmentation"]), mask)
            assert ann["area"] == int(mask.sum()) and ann["iscrowd"] == 0
    assert [a["id"] for a in gt["annotations"]] == [1, 2, 3, 4]


def test_gt_evaluated_against_itself_is_perfect(bop_root, tmp_path, writers):
    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval

    split = writers.write_lines(tmp_path / "test.txt", ["000048 000001", "000048 000002"])
    export_gt("ycbv", bop_root, split, tmp_path / "gt.json", progress=False)
    dataset = open_split("ycbv", bop_root, split)
    records = []
    for index in range(len(dataset)):
        sample = dataset[index]
        records += prediction_records(sample.image_id, torch.from_numpy(sample.boxes),
                                      np.ones(len(sample.labels)), sample.labels,
                                      torch.from_numpy(sample.masks)[:, None].float())
    write_predictions(tmp_path / "pred.json", records)
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        coco = COCO(str(tmp_path / "gt.json"))
        for iou_type in ("bbox", "segm"):
            evaluation = COCOeval(coco, coco.loadRes(str(tmp_path / "pred.json")), iou_type)
            evaluation.evaluate()
            evaluation.accumulate()
            evaluation.summarize()
            assert evaluation.stats[1] == pytest.approx(1.0)  # AP at IoU 0.5


def test_prediction_records_format():
    masks = np.zeros((2, 6, 8), dtype=bool)
    masks[0, 1:3, 2:5] = True
    masks[1, 4:6, 0:1] = True
    records = prediction_records(7, np.array([[2, 1, 5, 3], [0, 4, 1, 6]], np.float32),
                                 np.array([0.9, 0.25]), np.array([3, 1]), masks)
    assert [r["image_id"] for r in records] == [7, 7]
    assert [r["category_id"] for r in records] == [3, 1]
    assert records[0]["bbox"] == [2.0, 1.0, 3.0, 2.0] and records[1]["score"] == 0.25
    for record, mask in zip(records, masks):
        assert record["segmentation"]["size"] == [6, 8]
        assert isinstance(record["segmentation"]["counts"], str)
        np.testing.assert_array_equal(mask_utils.decode(record["segmentation"]), mask)
        reference = mask_utils.encode(np.asfortranarray(mask.astype(np.uint8)))
        assert record["segmentation"]["counts"] == reference["counts"].decode()
    json.dumps(records)
    assert prediction_records(1, np.zeros((0, 4)), [], [], np.zeros((0, 6, 8))) == []


def test_prediction_records_reject_bad_input():
    with pytest.raises(ValueError, match="threshold the mask probabilities first"):
        prediction_records(1, [[0, 0, 1, 1]], [0.5], [1], np.full((1, 4, 4), 0.7))
    with pytest.raises(ValueError, match="1 boxes, 2 scores and 1 labels"):
        prediction_records(1, [[0, 0, 1, 1]], [0.5, 0.4], [1], np.ones((1, 4, 4)))
    with pytest.raises(ValueError, match=r"masks must be \(1, H, W\)"):
        prediction_records(1, [[0, 0, 1, 1]], [0.5], [1], np.ones((2, 4, 4)))


def test_write_predictions_is_a_json_list(tmp_path):
    write_predictions(tmp_path / "sub" / "p.json", [{"image_id": 1}])
    assert json.loads((tmp_path / "sub" / "p.json").read_text()) == [{"image_id": 1}]
