"""`fastsegm pretrain` on a micro synthetic FEATURE-TASK written by `fastsegm synth`."""

from __future__ import annotations

import pytest

from fastsegm.cli import main
from fastsegm.models import load_pretrained


@pytest.fixture(scope="module")
def feature_task(tmp_path_factory):
    root = tmp_path_factory.mktemp("feature_task")
    assert main(["-q", "synth", "--scale", "micro", "--only", "synth_feature", "--out", str(root)]) == 0
    assert main(["-q", "splits", "--dataset", "synth_feature", "--root", str(root / "synth_feature"),
                 "--out", str(root / "splits")]) == 0
    return root


def _args(root, out, *extra):
    return ["-q", "pretrain", "--preset", "tiny_c4", "--dataset", "synth_feature",
            "--root", str(root / "synth_feature"), "--train-split", str(root / "splits" / "train.txt"),
            "--out", str(out), *extra]


def test_pretrain_command_writes_a_loadable_model_with_config_and_flags(feature_task, tmp_path):
    config = tmp_path / "pretrain.yaml"
    config.write_text("batch_size: 2\nwarmup_iterations: 1\nepochs: 5\nlog_every: 1\n"
                      "preset_options: {width: 32, head_width: 64, bottleneck: 16, mask_width: 16}\n")
    out = tmp_path / "feature.pt"
    assert main(_args(feature_task, out, "--config", str(config), "--iterations", "2", "--seed", "4",
                      "--val-split", str(feature_task / "splits" / "val.txt"))) == 0
    model, taps, metadata = load_pretrained(out)
    assert metadata["config"]["iterations"] == 2 and metadata["config"]["epochs"] is None
    assert metadata["config"]["batch_size"] == 2 and metadata["seed"] == 4
    assert metadata["preset"]["options"]["width"] == 32
    assert metadata["preset"]["num_classes"] == 11  # 10 synthetic classes + background
    assert metadata["dataset"]["name"] == "synth_feature" and metadata["dataset"]["size"] == 24
    assert metadata["dataset"]["classes"]["1"] == "striped_disc"
    assert metadata["val_losses"]["loss"] > 0
    assert model.roi_heads.box_predictor.cls_score.out_features == 11


def test_pretrain_command_reports_bad_config_files(feature_task, tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("iterations: 3\nmomentum: 0.9\n")
    assert main(_args(feature_task, tmp_path / "x.pt", "--config", str(bad))) == 2
    assert "bad.yaml: unknown pretrain option(s) ['momentum']" in capsys.readouterr().err
    assert main(_args(feature_task, tmp_path / "x.pt", "--config", str(tmp_path / "none.yaml"))) == 2
    assert "none.yaml does not exist" in capsys.readouterr().err
    assert not (tmp_path / "x.pt").exists()
