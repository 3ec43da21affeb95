"""The robot setting's tables: false positives before / after an update, with and without
retraining the old detectors, and the depth-mask variant beside the true masks."""

from __future__ import annotations

import json

import pytest

from fastsegm.reporting.render import to_markdown
from fastsegm.reporting.robot_tables import (depth_mask_table, false_positive_table, read_depth_summaries,
                                             robot_tables)
from reporting_fakes import cell, paper_methods, resultset


def _row(trial, step, fp, mislabelled, objects=10):
    return {"run": "tiny", "dataset": "ycbv", "trial": trial, "seed": trial, "n_B": 10, "step": step,
            "new_classes": [step + 1], "old_classes": list(range(1, step + 1)), "images": 10, "objects": objects,
            "score_threshold": 0.0, "iou_threshold": 0.5,
            **{f"fp_{m}": v for m, v in zip(("before", "after", "after_no_retrain"), fp)},
            **{f"mislabelled_{m}": v for m, v in zip(("before", "after", "after_no_retrain"), mislabelled)}}


def test_the_false_positive_table_gives_each_update_the_total_and_the_finding():
    rows = [_row(0, 1, (10, 2, 8), (9, 1, 7)), _row(0, 2, (6, 2, 4), (5, 1, 3)),
            _row(1, 1, (12, 4, 8), (9, 3, 7)), _row(1, 2, (6, 0, 4), (5, 1, 3))]
    table = false_positive_table("ycbv", rows)
    assert [r[0] for r in table.rows] == ["1", "2", "all"]
    assert table.rows[0][5:8] == ["11.0 ± 1.0 (n=2)", "3.0 ± 1.0 (n=2)", "8.0 ± 0.0 (n=2)"]
    total = table.rows[-1]
    assert total[2:5] == ["20", "20", "2"]  # images and objects of one trial's updates, trials
    assert total[6:8] == ["4.0 ± 0.0 (n=2)", "12.0 ± 0.0 (n=2)"] and total[9:] == ["3.0 ± 1.0 (n=2)", "10.0 ± 0.0 (n=2)"]
    text = "\n".join(table.notes)
    assert "removes 67 % of the false positives that keeping them leaves (4.0 against 12.0" in text
    assert "removes 70 % of the new objects named as old" in text
    assert table.records[-1]["fp_after_mean"] == 4.0
    assert false_positive_table("ho3d", rows) is None


def test_a_count_that_could_not_be_made_leaves_its_total_open():
    rows = [_row(0, 1, (10, 2, None), (9, 1, None), objects=None), _row(0, 2, (6, 2, 4), (5, 1, 3))]
    table = false_positive_table("ycbv", rows)
    assert table.rows[-1][3] == "—" and table.rows[-1][7] == "—"
    assert not any("removes" in note for note in table.notes)
    assert "—" in to_markdown(table)


def test_the_depth_table_sets_the_depth_variant_beside_the_true_masks(tmp_path):
    methods = paper_methods(tmp_path, variants={"depth_masks": ["ours"]})
    results = resultset([cell("ours", dataset="ho3d", mAP50_segm=60.0, mAP50_bbox=70.0),
                         cell("ours@depth_masks", dataset="ho3d", n=1, n_expected=1, std=None, mAP50_segm=52.5,
                              mAP50_bbox=71.0, config={"variant": "depth_masks"})], dataset="ho3d")
    summary = {"dataset": "ho3d", "frames": 100, "kept": 80, "dropped": 18, "no_blob": 2, "mean_iou": 0.67,
               "mean_iou_kept": 0.71}
    table = depth_mask_table("ho3d", results, methods, summary)
    assert [r[1] for r in table.rows] == ["true", "from depth", "difference"]
    assert table.rows[2][3] == "+1.00" and table.rows[2][4] == "-7.50"
    assert "100 frames, 80 kept, 18 dropped by the coherence filter, 2 without a blob; mean IoU" in table.notes[-1]
    assert depth_mask_table("ycbv", results, methods, None) is None
    assert [t.name for t in robot_tables(["ho3d"], results, methods, [], {"ho3d": summary})] == ["depth_masks_ho3d"]


def test_a_depth_summary_is_checked(tmp_path):
    good = tmp_path / "a.json"
    good.write_text(json.dumps({"dataset": "d", "frames": 1, "kept": 1, "dropped": 0, "no_blob": 0, "mean_iou": 0.5}))
    assert read_depth_summaries([good])["d"]["kept"] == 1
    with pytest.raises(ValueError, match="a second depth-mask summary of dataset 'd'"):
        read_depth_summaries([good, good])
    bad = tmp_path / "b.json"
    bad.write_text(json.dumps({"dataset": "d"}))
    with pytest.raises(ValueError, match="b.json: not a depth_masks.json"):
        read_depth_summaries([bad])
