"""Same inputs, seed and threads on one machine -> the same numbers, through the real CLI.

Every training or predicting step calls fastsegm.determinism.configure_torch, which seeds the
global generators and asks torch for deterministic algorithms; these tests run steps twice in
this process and compare what they wrote, byte for byte. They also check that no CPU op of the
pipeline falls back to a non-deterministic implementation (torch warns about those).
"""

from __future__ import annotations

import warnings

import torch

from fastsegm.models.model_file import load_model_file

from .conftest import run_cli

#: Words of torch's warning for an op without a deterministic implementation (warn_only mode).
NONDETERMINISTIC_WARNING = "does not have a deterministic implementation"


def _check_no_nondeterministic_op(caught) -> None:
    found = [str(w.message) for w in caught if NONDETERMINISTIC_WARNING in str(w.message)]
    assert not found, found


def _train_predict_evaluate(micro, out, gt):
    run_cli("train", "--protocol", "ours_serial", "--model", micro.pretrained, "--dataset", "synth_ycbv",
            "--root", micro.data("synth_ycbv"), "--train-split", micro.split("synth_ycbv", "train"),
            "--config", micro.method_config, "--trial", "0", "--seed", "3", "--n-b", "2",
            "--out", out, "--run", "micro", "--threads", "1")
    run_cli("predict", "--model", out / "model_nB2.pt", "--dataset", "synth_ycbv",
            "--root", micro.data("synth_ycbv"), "--split", micro.split("synth_ycbv", "test"),
            "--out", out / "pred.json", "--threads", "1")
    run_cli("evaluate", "--gt", gt, "--pred", out / "pred.json", "--out", out / "metrics.json", "--no-coco")
    return (out / "pred.json").read_bytes(), (out / "metrics.json").read_bytes()


def test_train_predict_evaluate_twice_gives_identical_files(micro, tmp_path):
    gt = tmp_path / "gt.json"
    run_cli("export-gt", "--dataset", "synth_ycbv", "--root", micro.data("synth_ycbv"),
            "--split", micro.split("synth_ycbv", "test"), "--out", gt)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first = _train_predict_evaluate(micro, tmp_path / "first", gt)
        # Draws between the runs: a step that relied on the generators' state would now differ.
        torch.rand(1000)
        second = _train_predict_evaluate(micro, tmp_path / "second", gt)
    assert torch.are_deterministic_algorithms_enabled()
    _check_no_nondeterministic_op(caught)
    assert first[1] == second[1]  # metrics JSON
    assert first[0] == second[0]  # predictions JSON


def test_pretrain_twice_gives_identical_weights(micro, tmp_path):
    def pretrain(out):
        run_cli("pretrain", "--dataset", "synth_feature", "--root", micro.data("synth_feature"),
                "--train-split", micro.split("synth_feature", "train"), "--config", micro.pretrain_config,
                "--iterations", "12", "--out", out, "--seed", "5", "--threads", "1")
        return load_model_file(out).tensors

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first = pretrain(tmp_path / "a.pt")
        torch.rand(1000)
        second = pretrain(tmp_path / "b.pt")
    _check_no_nondeterministic_op(caught)
    assert first.keys() == second.keys()
    changed = [name for name in first if not torch.equal(first[name], second[name])]
    assert not changed, changed[:5]
