"""The baselines' learning-rate schedule, image order and config resolution."""

from __future__ import annotations

import pytest


def test_warmup_is_linear_from_a_third_then_constant():
    from fastsegm.baselines import FinetuneConfig, learning_rate

    config = FinetuneConfig()  # the paper's: 5e-4, 500 iterations from 1/3
    assert learning_rate(config, 0, 500) == pytest.approx(5e-4 / 3)
    assert learning_rate(config, 250, 500) == pytest.approx(5e-4 * (1 / 3 + 2 / 3 * 0.5))
    assert learning_rate(config, 500, 500) == learning_rate(config, 90_000, 500) == 5e-4
    assert learning_rate(config, 0, 0) == 5e-4  # no warm-up


def test_warmup_as_a_fraction_of_an_epoch():
    from fastsegm.baselines import FinetuneConfig

    assert FinetuneConfig(warmup_epochs=0.25).warmup_length(200) == 50
    assert FinetuneConfig(warmup_iterations=500).warmup_length(200) == 500


def test_paper_defaults():
    from fastsegm.baselines import FinetuneConfig

    config = FinetuneConfig()
    assert (config.lr, config.momentum, config.weight_decay, config.batch_size) == (5e-4, 0.9, 1e-4, 1)
    assert config.warmup_start_factor == pytest.approx(1 / 3) and config.warmup_iterations == 500
    # Where the paper is silent, maskrcnn-benchmark's / the authors' fine-tuning configs.
    assert (config.bias_lr_factor, config.bias_weight_decay) == (2.0, 0.0)
    assert config.network_options() == {"rpn_pre_nms_top_n_train": 1000, "rpn_post_nms_top_n_train": 300,
                                        "box_nms_thresh": 0.3}
    assert FinetuneConfig(box_nms_thresh=None, rpn_pre_nms_top_n_train=None).network_options() == {
        "rpn_post_nms_top_n_train": 300}


def _small_net():
    from torch import nn

    net = nn.Sequential(nn.Conv2d(3, 4, 3), nn.GroupNorm(2, 4), nn.Linear(4, 2))
    for parameter in net[1].parameters():  # a frozen norm layer: its bias is no group's
        parameter.requires_grad_(False)
    return net


def test_optimizer_groups_biases_at_twice_the_lr_without_decay():
    from fastsegm.baselines import FinetuneConfig, learning_rate
    from fastsegm.baselines.schedule import is_bias, make_optimizer, set_learning_rate

    net = _small_net()
    optimizer = make_optimizer(net.named_parameters(), FinetuneConfig())
    weights, biases = optimizer.param_groups
    assert [p is q for p, q in zip(weights["params"], [net[0].weight, net[2].weight])] == [True, True]
    assert [p is q for p, q in zip(biases["params"], [net[0].bias, net[2].bias])] == [True, True]
    assert (weights["lr"], weights["weight_decay"]) == (5e-4, 1e-4)
    assert (biases["lr"], biases["weight_decay"]) == (1e-3, 0.0)
    assert optimizer.defaults["momentum"] == 0.9
    # The warm-up scales each group's own rate.
    set_learning_rate(optimizer, learning_rate(FinetuneConfig(), 0, 500))
    assert weights["lr"] == pytest.approx(5e-4 / 3) and biases["lr"] == pytest.approx(2 * 5e-4 / 3)
    assert is_bias("roi_heads.box_predictor.bbox_pred.bias") and not is_bias("rpn.head.bias_conv.weight")


def test_optimizer_one_rule_for_all_as_the_tiny_configs():
    from fastsegm.baselines import FinetuneConfig
    from fastsegm.baselines.schedule import make_optimizer

    config = FinetuneConfig(lr=0.01, bias_lr_factor=1, bias_weight_decay=None)
    groups = make_optimizer(_small_net().named_parameters(), config).param_groups
    assert [(g["lr"], g["weight_decay"]) for g in groups] == [(0.01, 1e-4), (0.01, 1e-4)]
    only_weights = _small_net()
    for name, parameter in only_weights.named_parameters():
        parameter.requires_grad_(name == "0.weight")
    groups = make_optimizer(only_weights.named_parameters(), FinetuneConfig()).param_groups
    assert len(groups) == 1 and groups[0]["lr_factor"] == 1.0  # no empty group
    frozen = _small_net().requires_grad_(False)
    with pytest.raises(ValueError, match="no trainable parameters"):
        make_optimizer(frozen.named_parameters(), FinetuneConfig())


def test_finetune_settings_are_the_schema_keys():
    import dataclasses

    from fastsegm.baselines import FinetuneConfig
    from fastsegm.plan import load_schema

    keys = set(load_schema()["$defs"]["baseline_section"]["properties"])
    assert keys == {f.name for f in dataclasses.fields(FinetuneConfig)}


def test_epoch_order():
    from fastsegm.baselines import epoch_order

    assert epoch_order(6, seed=0, epoch=0, shuffle=False) == list(range(6))
    first = epoch_order(50, seed=0, epoch=0, shuffle=True)
    assert sorted(first) == list(range(50)) and first != list(range(50))
    assert first == epoch_order(50, seed=0, epoch=0, shuffle=True)
    assert first != epoch_order(50, seed=0, epoch=1, shuffle=True)
    assert first != epoch_order(50, seed=1, epoch=0, shuffle=True)


def test_epochs_per_dataset_and_baseline():
    from fastsegm.baselines import resolve_config

    values = {"lr": 0.01, "time_budgets": [5, 10],
              "epochs": {"synth_ycbv": {"full": 3, "output_layers": 6}, "default": 2}}
    config, extras = resolve_config(values, "synth_ycbv", "output_layers")
    assert config.epochs == 6 and config.lr == 0.01 and extras == {"time_budgets": [5, 10]}
    assert resolve_config(values, "synth_ho3d", "full")[0].epochs == 2
    assert resolve_config(values, "synth_ycbv", "full", epochs=1, lr=None)[0].epochs == 1
    with pytest.raises(ValueError, match="no entry for dataset 'synth_ycbv' and baseline 'store_features'"):
        resolve_config(values, "synth_ycbv", "store_features")


@pytest.mark.parametrize("values, message", [
    ({"learning_rate": 0.1}, "unknown finetune option"),
    ({"lr": -1.0}, "need lr > 0"),
    ({"epochs": 0}, "epochs must be >= 1"),
    ({"warmup_start_factor": 0.0}, "warmup_start_factor"),
    ({"store_dtype": "int8"}, "store_dtype"),
    ({"bias_lr_factor": 0}, "bias_lr_factor must be a number > 0"),
    ({"bias_weight_decay": -1e-4}, "bias_weight_decay must be >= 0"),
    ({"rpn_pre_nms_top_n_train": 0}, "rpn_pre_nms_top_n_train must be an integer >= 1"),
    ({"rpn_post_nms_top_n_train": 0}, "rpn_post_nms_top_n_train must be an integer >= 1"),
    # Not a whole number: the type check where the file is read names the key first.
    ({"rpn_post_nms_top_n_train": 2.5}, "'rpn_post_nms_top_n_train' must be an integer or null, got 2.5"),
    ({"box_nms_thresh": 1.5}, "box_nms_thresh must be in \\(0, 1\\]"),
])
def test_bad_config_values(values, message):
    from fastsegm.baselines import resolve_config

    with pytest.raises(ValueError, match=message):
        resolve_config(values, "synth_ycbv", "full", source="cfg.yaml")


def test_config_files(tmp_path):
    from fastsegm.baselines.schedule import read_config_file

    with pytest.raises(FileNotFoundError, match="does not exist"):
        read_config_file(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("lr: [0.1\n")
    with pytest.raises(ValueError, match="not valid YAML"):
        read_config_file(bad)
    listing = tmp_path / "list.yaml"
    listing.write_text("- 1\n- 2\n")
    with pytest.raises(ValueError, match="expected a mapping"):
        read_config_file(listing)


def test_the_shipped_configs_resolve_for_every_dataset_and_baseline():
    import json
    from pathlib import Path

    import yaml

    from fastsegm.baselines import BASELINES, resolve_config
    from fastsegm.plan import Plan

    folder = Path(__file__).resolve().parents[2] / "workflow" / "config"
    extra = {"paper": {"ycbv_root": "/d/ycbv", "ho3d_root": "/d/ho3d", "coco_weights": "/w/coco.pth"}}
    for name in ("default", "paper"):
        plan = Plan({**yaml.safe_load((folder / f"{name}.yaml").read_text()), **extra.get(name, {})})
        assert all(b > 0 for b in plan.config["budgets_s"])
        for dataset in plan.targets:
            for baseline in BASELINES:
                values = json.loads(plan.settings_json(dataset, baseline))  # the DAG's settings file
                config, _extras = resolve_config(values, dataset, baseline, source=name)
                assert config.epochs >= 1
            if name == "paper" and dataset == "ycbv":
                paper = resolve_config(json.loads(plan.settings_json("ycbv", "output_layers")), "ycbv",
                                       "output_layers")[0]
                assert (paper.epochs, paper.lr, paper.warmup_iterations) == (8, 5e-4, 500)
                assert (paper.bias_lr_factor, paper.bias_weight_decay) == (2, 0)
                assert paper.network_options() == {"rpn_pre_nms_top_n_train": 1000,
                                                   "rpn_post_nms_top_n_train": 300, "box_nms_thresh": 0.3}
            if name == "default":
                tiny = resolve_config(json.loads(plan.settings_json(dataset, "full")), dataset, "full")[0]
                assert (tiny.bias_lr_factor, tiny.bias_weight_decay) == (1, None)
                assert tiny.box_nms_thresh == 0.3
