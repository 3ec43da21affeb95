"""`fastsegm evaluate` on the command line: METRICS.json contents, meta options, error exits."""

from __future__ import annotations

import json

import pytest

from evaluation_cases import det, make_gt
from fastsegm.cli import main

A, B = [0, 0, 10, 10], [20, 20, 30, 30]


@pytest.fixture
def files(tmp_path):
    gt = make_gt([(1, 1, A), (1, 2, B)])
    preds = [det(1, 1, A, 0.9), det(1, 2, B, 0.8), det(1, 2, A, 0.3)]
    (tmp_path / "gt.json").write_text(json.dumps(gt))
    (tmp_path / "pred.json").write_text(json.dumps(preds))
    return tmp_path


def test_writes_metrics_with_meta_and_coco(files, capsys):
    meta = files / "meta.json"
    meta.write_text(json.dumps({"run": "micro", "method": "ours", "trial": 1, "n_B": 5}))
    out = files / "out" / "metrics.json"
    code = main(["-q", "evaluate", "--gt", str(files / "gt.json"), "--pred", str(files / "pred.json"),
                 "--out", str(out), "--box-convention", "voc", "--meta-json", str(meta),
                 "--meta", "trial=2", "--meta", "shuffle=false", "--meta", "budget_s=60",
                 "--meta", "variant=null"])
    assert code == 0
    metrics = json.loads(out.read_text())
    assert metrics["mAP50_bbox"] == pytest.approx(100.0) and metrics["box_convention"] == "voc"
    assert metrics["meta"] == {"run": "micro", "dataset": None, "method": "ours", "variant": None,
                               "trial": 2, "seed": None, "n_B": 5, "budget_s": 60.0,
                               "shuffle": False}
    assert set(metrics["coco"]) == {"AP50_bbox", "AP50_segm", "AP70_bbox", "AP70_segm"}
    assert set(metrics["per_class"]) == {"mug", "banana", "drill"}
    assert metrics["per_class"]["banana"]["category_id"] == 2
    assert json.loads(capsys.readouterr().out)["mAP50_segm"] == 100.0
    assert [p.name for p in out.parent.iterdir()] == ["metrics.json"]   # no temporary left


def test_no_coco_writes_null(files):
    out = files / "metrics.json"
    assert main(["-q", "evaluate", "--gt", str(files / "gt.json"), "--pred", str(files / "pred.json"),
                 "--out", str(out), "--no-coco"]) == 0
    assert json.loads(out.read_text())["coco"] is None


@pytest.mark.parametrize("extra, message", [
    (["--meta", "trial=first"], "--meta trial=first: expected int"),
    (["--meta", "colour=red"], "--meta colour: unknown field"),
    (["--meta", "shuffle=maybe"], "expected bool"),
    (["--meta", "trial"], "expected KEY=VALUE"),
])
def test_bad_meta_is_an_error_exit(files, capsys, extra, message):
    code = main(["evaluate", "--gt", str(files / "gt.json"), "--pred", str(files / "pred.json"),
                 "--out", str(files / "m.json"), *extra])
    assert code == 2
    assert message in capsys.readouterr().err
    assert not (files / "m.json").exists()


def test_bad_meta_json_and_bad_predictions_are_error_exits(files, capsys):
    meta = files / "meta.json"
    meta.write_text(json.dumps({"trial": "one"}))
    assert main(["evaluate", "--gt", str(files / "gt.json"), "--pred", str(files / "pred.json"),
                 "--out", str(files / "m.json"), "--meta-json", str(meta)]) == 2
    assert "meta field 'trial': expected int or null" in capsys.readouterr().err
    (files / "pred.json").write_text(json.dumps([{"image_id": 4}]))
    assert main(["evaluate", "--gt", str(files / "gt.json"), "--pred", str(files / "pred.json"),
                 "--out", str(files / "m.json")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("fastsegm evaluate: error: ") and "predictions[0]" in err
    assert "missing key(s)" in err
