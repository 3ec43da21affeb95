"""fastsegm tune: a grid on the validation split, the chosen values in a file training reads."""

from __future__ import annotations

import csv
import json

import pytest

from fastsegm.protocols.method_config import load_method_config, resolve_protocol_config
from fastsegm.protocols.runner import ProtocolRunner
from fastsegm.protocols.tune import select_grid_point, tune_protocol

from .conftest import run_cli


def test_tune_writes_the_grid_and_the_best_values(micro, tmp_path, monkeypatch):
    fits = []
    original = ProtocolRunner._fit

    def counting_fit(self, modules, *args, **kwargs):
        fits.append(list(modules))
        return original(self, modules, *args, **kwargs)

    monkeypatch.setattr(ProtocolRunner, "_fit", counting_fit)
    import fastsegm.data.coco_writers as writers

    scored, gt_document = [], writers.gt_document
    monkeypatch.setattr(writers, "gt_document", lambda split, **kw: scored.append(len(split)) or gt_document(split, **kw))
    out = tmp_path / "tune"
    run_cli("tune", "--protocol", "ours", "--model", micro.pretrained, "--dataset", "synth_ycbv",
            "--root", micro.data("synth_ycbv"), "--train-split", micro.split("synth_ycbv", "train"),
            "--val-split", micro.split("synth_ycbv", "val"), "--config", micro.method_config, "--seed", "0",
            "--n-b", "2", "--sigma", "4,20", "--lambda", "1e-3", "--modules", "segmentation", "--out", out,
            "--val-images", "5")
    # Only the module being tuned is refitted: RPN and detection are fitted once.
    assert fits == [["rpn", "detection", "segmentation"], ["segmentation"]]
    assert scored == [5]  # the grid is scored on 5 images evenly spaced over the validation split
    with open(out / "tune.csv", newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert [(r["module"], float(r["sigma"]), float(r["lambda"])) for r in rows] == \
        [("segmentation", 4.0, 1e-3), ("segmentation", 20.0, 1e-3)]
    assert sum(r["selected"] == "True" for r in rows) == 1
    chosen = next(r for r in rows if r["selected"] == "True")
    assert float(chosen["mAP50_segm"]) == max(float(r["mAP50_segm"]) for r in rows)
    settings = resolve_protocol_config(load_method_config([micro.method_config, out / "best.yaml"]),
                                       "synth_ycbv", "ours")
    assert settings["heads"]["segmentation"]["sigma"] == float(chosen["sigma"])
    assert settings["heads"]["segmentation"]["M"] == 100  # the base config still applies


@pytest.mark.parametrize("change, message", [
    ({"sigmas": [0.0]}, "sigma grid values must be positive"),
    ({"lambdas": []}, "the lambda grid is empty"),
    ({"modules": ["rpn"], "protocol": "oos"}, r"fits \['detection', 'segmentation'\]; cannot tune \['rpn'\]"),
    ({"val_split": "missing.txt"}, "validation split file .*missing.txt does not exist"),
])
def test_bad_tune_requests_are_named(micro, tmp_path, change, message):
    args = {"protocol": "ours", "sigmas": [5.0], "lambdas": [1e-3], "modules": None,
            "val_split": micro.split("synth_ycbv", "val")}
    args.update({k: (tmp_path / v if k == "val_split" else v) for k, v in change.items()})
    with pytest.raises((ValueError, FileNotFoundError), match=message):
        tune_protocol(args["protocol"], micro.pretrained, "synth_ycbv", micro.data("synth_ycbv"),
                      micro.split("synth_ycbv", "train"), args["val_split"], micro.method_config, 0, 2,
                      args["sigmas"], args["lambdas"], tmp_path / "out", modules=args["modules"], progress=False)


def test_ties_keep_the_configured_value_else_the_first_in_grid_order():
    # A saturated validation split: every point scores 100, so nothing argues for moving away
    # from the configured sigma / lambda.
    saturated = [(5.0, 1e-3, 100.0), (10.0, 1e-3, 100.0), (20.0, 1e-3, 100.0)]
    assert select_grid_point(saturated, (10.0, 1e-3)) == 1
    assert select_grid_point(saturated, (15.0, 1e-3)) == 0   # configured value not on the grid
    # A strictly better point wins over the configured one.
    assert select_grid_point([(5.0, 1e-3, 90.0), (10.0, 1e-3, 80.0)], (10.0, 1e-3)) == 0
    # A tie among the best but not with the configured value: the first of the best.
    assert select_grid_point([(5.0, 1e-3, 70.0), (10.0, 1e-3, 90.0), (20.0, 1e-3, 90.0)], (5.0, 1e-3)) == 1


def test_tune_searches_a_heads_own_parameters(micro, tmp_path):
    out = tmp_path / "tune_bank"
    run_cli("tune", "--protocol", "ours", "--head", "memory_bank", "--model", micro.pretrained,
            "--dataset", "synth_ycbv", "--root", micro.data("synth_ycbv"),
            "--train-split", micro.split("synth_ycbv", "train"), "--val-split", micro.split("synth_ycbv", "val"),
            "--config", micro.method_config, "--seed", "0", "--n-b", "2", "--grid", "top_k=1,5",
            "temperature=0.1", "--modules", "segmentation", "--out", out)
    with open(out / "tune.csv", newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert [(r["head"], r["params"], r["sigma"]) for r in rows] == [
        ("memory_bank", '{"temperature": 0.1, "top_k": 1}', ""), ("memory_bank", '{"temperature": 0.1, "top_k": 5}', "")]
    chosen = next(r for r in rows if r["selected"] == "True")
    config = load_method_config([micro.method_config, out / "best.yaml"])
    heads = config["datasets"]["synth_ycbv"]["ours"]["heads"]
    assert heads == {"segmentation": {"memory_bank": {"top_k": json.loads(chosen["params"])["top_k"],
                                                      "temperature": 0.1}}}
    settings = resolve_protocol_config(config, "synth_ycbv", "ours")
    assert settings["heads"]["segmentation"]["memory_bank"]["top_k"] in (1, 5)


def test_a_grid_parameter_the_head_lacks_is_named(micro, tmp_path):
    with pytest.raises(ValueError, match=r"segmentation's head 'memory_bank' has no parameter\(s\) \['topk'\]; "
                                         r"its parameters are \['M', 'minibootstrap', 'temperature', 'top_k'\]"):
        tune_protocol("ours", micro.pretrained, "synth_ycbv", micro.data("synth_ycbv"),
                      micro.split("synth_ycbv", "train"), micro.split("synth_ycbv", "val"), micro.method_config,
                      0, 2, None, None, tmp_path / "out", modules=["segmentation"], progress=False,
                      grid={"topk": [1, 2]}, head="memory_bank")
    with pytest.raises(ValueError, match="the grid is empty"):
        tune_protocol("ours", micro.pretrained, "synth_ycbv", micro.data("synth_ycbv"),
                      micro.split("synth_ycbv", "train"), micro.split("synth_ycbv", "val"), micro.method_config,
                      0, 2, None, None, tmp_path / "out", progress=False)
