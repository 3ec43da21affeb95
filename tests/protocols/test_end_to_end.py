"""Micro scale, through the real CLI: pretrain -> extract -> train (each protocol) -> predict -> evaluate.

Real learning: each protocol's target-task mAP on the FEATURE-TASK-trained network clearly beats
the same protocol on a randomly initialised network of the same preset (the features matter).
"""

from __future__ import annotations

import json

import pytest

from fastsegm.models.model_file import load_model_file
from fastsegm.timing import read_timing_csv

from .conftest import one_torch_thread, run_cli

PROTOCOLS = ("ours", "ours_serial", "oos")
#: The split the protocols are scored on: the 6 test keyframes and the 40 validation frames of the
#: same scenes. On the 6 keyframes alone one image moves mAP50 by several points (issue 14).
EVAL_SPLIT = "test_val"
#: Points of mAP50 segm on EVAL_SPLIT the pre-trained features must win by. Measured by
#: benchmarks/micro_margins.py (pre-training seeds 0, 1, 2 x torch threads 1, 2; the random twin
#: seeded alike): pre-trained minus random 7.5-34.0 points over the 18 runs (0.8-20.0 at
#: the earlier learning rate, see conftest), so half the smallest gap. A random network
#: scored 0.1-2.5 in every run, so two random networks differ by less than this and fail.
MARGIN = 3.5


def _train(micro, tmp_path, protocol: str, model, tag: str, cache=None):
    out = tmp_path / f"{tag}_{protocol}"
    args = ["train", "--protocol", protocol, "--model", model, "--dataset", "synth_ycbv",
            "--root", micro.data("synth_ycbv"), "--train-split", micro.split("synth_ycbv", "train"),
            "--config", micro.method_config, "--trial", "0", "--seed", "0", "--n-b", "2,3",
            "--out", out, "--run", "micro"]
    run_cli(*args, *(["--cache", cache] if cache else []))
    return out


def _predict_evaluate(micro, tmp_path, out, split_name: str, split) -> dict:
    gt = tmp_path / f"gt_{split_name}.json"
    if not gt.exists():
        run_cli("export-gt", "--dataset", "synth_ycbv", "--root", micro.data("synth_ycbv"),
                "--split", split, "--out", gt)
    pred, metrics = out / f"pred_nB3_{split_name}.json", out / f"metrics_nB3_{split_name}.json"
    run_cli("predict", "--model", out / "model_nB3.pt", "--dataset", "synth_ycbv",
            "--root", micro.data("synth_ycbv"), "--split", split, "--out", pred)
    meta = load_model_file(out / "model_nB3.pt").metadata["metadata"]["meta"]
    meta_file = out / "meta_nB3.json"  # written by `fastsegm train` beside the model
    assert json.loads(meta_file.read_text()) == meta
    run_cli("evaluate", "--gt", gt, "--pred", pred, "--out", metrics, "--meta-json", meta_file, "--no-coco")
    return json.loads(metrics.read_text())


def run_end_to_end(micro, tmp_path, eval_splits: dict) -> dict:
    """Every protocol on both networks of `micro`, scored on each of `eval_splits` (name -> split file).

    Returns (network, protocol) -> {"out": the train folder, "metrics": {split name: metrics JSON}},
    network being "pretrained" or "random". benchmarks/micro_margins.py runs this same function.
    """
    # `fastsegm extract` first: Ours' training then reuses that cache instead of extracting again.
    cache = tmp_path / "ours_cache"
    run_cli("extract", "--model", micro.pretrained, "--dataset", "synth_ycbv",
            "--root", micro.data("synth_ycbv"), "--train-split", micro.split("synth_ycbv", "train"),
            "--out", cache / "extraction_rpn-detection-segmentation", "--n-b", "3", "--bs", "50",
            "--seed", "0")
    found = {}
    for protocol in PROTOCOLS:
        for network, model in (("pretrained", micro.pretrained), ("random", micro.random_init)):
            out = _train(micro, tmp_path, protocol, model, network,
                         cache if protocol == "ours" and network == "pretrained" else None)
            found[(network, protocol)] = {"out": out, "metrics": {
                name: _predict_evaluate(micro, tmp_path, out, name, split) for name, split in eval_splits.items()}}
    return found


@pytest.fixture(scope="module")
def results(micro, tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("end_to_end")
    with one_torch_thread():
        found = run_end_to_end(micro, tmp_path, {EVAL_SPLIT: micro.split("synth_ycbv", EVAL_SPLIT)})
    return {key: {"out": value["out"], "metrics": value["metrics"][EVAL_SPLIT]} for key, value in found.items()}


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_pretrained_features_beat_random_features(results, protocol):
    trained = results[("pretrained", protocol)]["metrics"]
    random = results[("random", protocol)]["metrics"]
    assert trained["mAP50_segm"] >= random["mAP50_segm"] + MARGIN, (protocol, trained["mAP50_segm"],
                                                                  random["mAP50_segm"])
    # No bbox assertion: a random network's RPN still proposes boxes the detection heads can score,
    # and the measured bbox gap was not stable (0.3-23.3 mAP50 bbox, pre-trained minus random).
    assert trained["meta"]["method"] == protocol and trained["meta"]["n_B"] == 3
    assert trained["meta"]["run"] == "micro" and trained["meta"]["trial"] == 0


def test_ours_reused_the_extract_commands_cache(results):
    out = results[("pretrained", "ours")]["out"]
    extraction = [r for r in read_timing_csv(out / "timing.csv") if r["phase"] == "extraction"]
    passes = load_model_file(out / "model_nB3.pt").metadata["metadata"]["passes"]
    assert len(extraction) == 1 and passes[0]["cache_dir"].endswith("ours_cache/extraction_rpn-detection-segmentation")
    assert not (out / "cache").exists()
