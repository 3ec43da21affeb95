"""The tuning tables: tune.csv grids read, ordered by the methods table, the chosen points marked."""

from __future__ import annotations

import csv

import pytest

from fastsegm.protocols.tune import TUNE_COLUMNS
from fastsegm.reporting.methods import load_methods
from fastsegm.reporting.tuning import read_tuning_csv, tuning_tables


def _write(path, rows):
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=TUNE_COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({"dataset": "synth_ycbv", "protocol": "ours", "n_B": 5, "seed": 0,
                             "mAP50_bbox": 1.0, "mAP50_segm": 2.0, "mAP70_bbox": 0.5, "mAP70_segm": 0.25, **row})
    return path


@pytest.fixture
def methods(tmp_path):
    path = tmp_path / "methods.yaml"
    path.write_text("methods:\n"
                    "  - {name: ours, label: Ours, kind: protocol, protocol: ours, head: falkon}\n"
                    "  - {name: oos, label: O-OS, kind: protocol, protocol: oos, head: falkon}\n")
    return load_methods(path)


def test_tables_follow_the_methods_order_and_mark_the_choice(tmp_path, methods):
    oos = _write(tmp_path / "oos.csv", [
        {"method": "oos", "module": "detection", "sigma": 5, "lambda": 1e-3, "selection_metric": "mAP50_bbox",
         "selected": True}])
    ours = _write(tmp_path / "ours.csv", [
        {"method": "ours", "module": "segmentation", "sigma": 10, "lambda": 1e-5, "selection_metric": "mAP50_segm",
         "selected": False, "mAP50_segm": 7.5},
        {"method": "ours", "module": "rpn", "sigma": 20, "lambda": 1e-3, "selection_metric": "mAP50_bbox",
         "selected": True}])
    (table,) = tuning_tables([oos, ours], methods)
    assert table.name == "tuning_synth_ycbv"
    assert [r[:2] for r in table.rows] == [["Ours", "rpn"], ["Ours", "segmentation"], ["O-OS", "detection"]]
    assert table.rows[1][5] == "7.50" and table.bold_rows == {0, 2}


def test_a_bad_tuning_file_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.csv does not exist"):
        read_tuning_csv(tmp_path / "missing.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("dataset,module\nx,rpn\n")
    with pytest.raises(ValueError, match=r"bad.csv: not a tune.csv .*missing columns \['method'"):
        read_tuning_csv(bad)
    broken = _write(tmp_path / "broken.csv", [{"method": "ours", "module": "rpn", "sigma": "wide", "lambda": 1,
                                               "selection_metric": "mAP50_bbox", "selected": True}])
    with pytest.raises(ValueError, match="broken.csv, line 2: bad value"):
        read_tuning_csv(broken)
