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
