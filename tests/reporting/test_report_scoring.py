"""What the report says about how its numbers were scored: conventions, intervals, cross-check."""

from fastsegm.reporting.scoring import conventions_text, from_metrics_json


def _record(ap="devkit", box="continuous", resamples=1000, coco=True):
    data = {"ap_convention": ap, "box_convention": box,
            "bootstrap": {"resamples": resamples, "seed": 0, "level": 0.95, "intervals": {}} if resamples else None,
            "coco": {"AP50_bbox": 50.0} if coco else None}
    return from_metrics_json(data, "m.json")


def test_one_convention_is_stated_once():
    text = "\n".join(conventions_text([_record(), _record()]))
    assert "AP convention devkit (devkit: recall against the float thresholds" in text
    assert "box IoU convention continuous" in text
    assert "coverage 0.95, 1000 resamples, seed 0" in text and "present in 2 of 2 files" in text
    assert "docs/evaluation.md" in text


def test_files_that_disagree_are_flagged_with_counts():
    text = "\n".join(conventions_text([_record(), _record(ap="authors", box="authors", resamples=0, coco=False),
                                       _record(ap="authors", box="authors")]))
    assert "AP convention **mixed**: authors (2 files), devkit (1 file)" in text
    assert "**mixed**: 1000 (2 files), not recorded (1 file) resamples" in text
    assert "present in 2 of 3 files" in text


def test_files_from_before_the_fields_existed_say_not_recorded():
    text = "\n".join(conventions_text([from_metrics_json({}, "old.json")]))
    assert "AP convention not recorded" in text and "present in 0 of 1 files" in text


def test_evaluate_tabulate_report_carry_intervals_and_conventions(tmp_path):
    """From `evaluate` to report.md: the intervals and the convention travel through results.csv."""
    import numpy as np
    from pycocotools import mask as mask_utils

    from fastsegm.atomic import write_json
    from fastsegm.evaluation import evaluate
    from fastsegm.provenance import RunMeta
    from fastsegm.reporting.report import build_report
    from fastsegm.reporting.tidy import load_tables, tabulate
    from reporting_fakes import paper_methods

    rng = np.random.default_rng(0)

    def rle(box):
        mask = np.zeros((32, 32), np.uint8)
        mask[box[1]:box[3], box[0]:box[2]] = 1
        encoded = mask_utils.encode(np.asfortranarray(mask))
        return {"size": [32, 32], "counts": encoded["counts"].decode()}

    boxes = [[int(x), int(y), int(x) + 8, int(y) + 8] for x, y in rng.integers(0, 20, size=(30, 2))]
    gt = {"images": [{"id": i + 1, "height": 32, "width": 32} for i in range(30)],
          "categories": [{"id": 1, "name": "mug"}],
          "annotations": [{"id": i + 1, "image_id": i + 1, "category_id": 1, "bbox": [b[0], b[1], 8, 8],
                           "segmentation": rle(b)} for i, b in enumerate(boxes)]}
    files = []
    for method, hit_rate in (("ours", 0.9), ("oos", 0.5)):
        preds = [{"image_id": i + 1, "category_id": 1, "bbox": [b[0], b[1], 8, 8], "score": float(rng.random()),
                  "segmentation": rle(b if rng.random() < hit_rate else [0, 0, 2, 2])} for i, b in enumerate(boxes)]
        meta = RunMeta(run="r", dataset="synth_ycbv", method=method, head="falkon", trial=0, seed=0, n_B=10,
                       shuffle=True)
        metrics = evaluate(gt, preds, meta=meta, coco=False, progress=False, bootstrap=200)
        files.append(tmp_path / "metrics" / f"{method}.json")
        write_json(files[-1], metrics)
    tabulate(files, [], tmp_path / "results.csv", tmp_path / "timings.csv")
    collected = load_tables(tmp_path / "results.csv", tmp_path / "timings.csv")
    report = build_report(collected, tmp_path / "out", paper_methods(tmp_path))
    text = (tmp_path / "out" / "report.md").read_text()
    assert "AP convention devkit" in text and "1000 resamples" not in text and "200 resamples" in text
    ours = report.measured.cell("synth_ycbv", "ours")
    low, high = ours.stat("mAP50_segm_ci_low").mean, ours.stat("mAP50_segm_ci_high").mean
    assert low < ours.stat("mAP50_segm").mean < high
    assert f"[{low:.2f}, {high:.2f}]" in text


def test_the_authors_perfect_score_a_hair_above_100_is_a_percentage():
    import pytest

    from fastsegm.reporting.collect import checked_percent

    assert checked_percent(100 * (1 + 2 ** -52), "m.json: mAP50_bbox") > 100.0
    with pytest.raises(ValueError, match="m.json: mAP50_bbox = 100.001: expected a percentage in"):
        checked_percent(100.001, "m.json: mAP50_bbox")
