"""The method config: merge order, the shipped tiny / paper files, and errors that name the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from fastsegm.protocols.method_config import load_method_config, merge, resolve_protocol_config

CONFIG_DIR = Path(__file__).resolve().parents[2] / "workflow" / "config"

#: docs/method.md#protocols, per (dataset, protocol): n_B, then (lambda, sigma) of rpn, detection, segmentation.
PAPER_TABLE = {
    ("ycbv", "ours"): (10, (1e-3, 50), (1e-5, 15), (1e-6, 10)),
    ("ycbv", "ours_serial"): (8, (1e-3, 50), (1e-5, 10), (1e-7, 25)),
    ("ho3d", "ours"): (12, (1e-4, 25), (1e-4, 15), (1e-5, 5)),
    ("ho3d", "ours_serial"): (7, (1e-4, 25), (1e-4, 15), (1e-5, 5)),
    ("ycbv", "oos"): (15, None, (1e-5, 15), (1e-6, 10)),
    ("ho3d", "oos"): (15, None, (1e-5, 25), (1e-6, 20)),
}


def _dag_settings(config_name: str, dataset: str, protocol: str, tmp_path) -> dict:
    """What `fastsegm train --config` reads of the settings file the DAG writes for one method."""
    import json

    import yaml

    from fastsegm.plan import Plan

    config = yaml.safe_load((CONFIG_DIR / f"{config_name}.yaml").read_text())
    plan = Plan({**config, "ycbv_root": "/d/ycbv", "ho3d_root": "/d/ho3d", "coco_weights": "/w/coco.pth"}
                if config_name == "paper" else config)
    path = tmp_path / f"{dataset}_{protocol}.yaml"
    path.write_text(yaml.safe_dump(json.loads(plan.settings_json(dataset, protocol))))
    return resolve_protocol_config(load_method_config(path), dataset, protocol)


@pytest.mark.parametrize("key", sorted(PAPER_TABLE))
def test_paper_config_holds_the_spec_table(key, tmp_path):
    dataset, protocol = key
    settings = _dag_settings("paper", dataset, protocol, tmp_path)
    n_B, rpn, detection, segmentation = PAPER_TABLE[key]
    assert settings["benchmark_n_B"] == n_B and n_B in settings["n_B"] and settings["BS"] == 2000
    heads = settings["heads"]
    for module, expected in (("rpn", rpn), ("detection", detection), ("segmentation", segmentation)):
        if expected is not None:
            assert (heads[module]["lambda"], heads[module]["sigma"]) == pytest.approx(expected), module
    assert (heads["rpn"]["M"], heads["detection"]["M"], heads["segmentation"]["M"]) == (1000, 1000, 500)
    assert settings["extraction"]["r"] == 0.3


@pytest.mark.parametrize("dataset", ["synth_ycbv", "synth_ho3d"])
@pytest.mark.parametrize("protocol", ["ours", "ours_serial", "oos"])
def test_tiny_config_resolves_for_every_target_and_protocol(dataset, protocol, tmp_path):
    settings = _dag_settings("default", dataset, protocol, tmp_path)
    assert settings["benchmark_n_B"] in settings["n_B"] and settings["BS"] == 500


def test_sections_merge_defaults_then_dataset_then_protocol():
    config = {"defaults": {"BS": 100, "n_B": [2, 4], "heads": {"rpn": {"sigma": 7.0}}},
              "datasets": {"synth_ycbv": {"all": {"BS": 50, "heads": {"rpn": {"lambda": 0.5}}},
                                          "ours": {"n_B": 3, "heads": {"detection": {"M": 64}}}}}}
    ours = resolve_protocol_config(config, "synth_ycbv", "ours")
    assert ours["BS"] == 50 and ours["n_B"] == [3] and ours["benchmark_n_B"] == 3
    assert ours["heads"]["rpn"]["sigma"] == 7.0 and ours["heads"]["rpn"]["lambda"] == 0.5
    assert ours["heads"]["detection"]["M"] == 64 and ours["heads"]["segmentation"]["M"] == 500
    oos = resolve_protocol_config(config, "synth_ycbv", "oos")
    assert oos["n_B"] == [2, 4] and oos["heads"]["detection"]["M"] == 1000
    other = resolve_protocol_config(config, "synth_ho3d", "ours")
    assert other["BS"] == 100 and other["heads"]["rpn"]["lambda"] == 1e-3  # the built-in default
    assert resolve_protocol_config(None, "ycbv", "ours")["BS"] == 2000


def test_later_files_win(tmp_path):
    first, second = tmp_path / "a.yaml", tmp_path / "b.yaml"
    first.write_text("defaults: {BS: 10, heads: {segmentation: {sigma: 3, lambda: 0.1}}}\n")
    second.write_text("datasets: {synth_ycbv: {ours: {heads: {segmentation: {sigma: 9}}}}}\n")
    settings = resolve_protocol_config(load_method_config([first, second]), "synth_ycbv", "ours")
    assert settings["heads"]["segmentation"]["sigma"] == 9 and settings["heads"]["segmentation"]["lambda"] == 0.1
    assert merge({"a": {"b": 1, "c": [1]}}, {"a": {"c": [2]}}) == {"a": {"b": 1, "c": [2]}}


@pytest.mark.parametrize("config, message", [
    ({"default": {}}, r"unknown key\(s\) \['default'\]"),
    ({"defaults": {"bs": 5}}, r"defaults: unknown key\(s\) \['bs'\]"),
    ({"datasets": {"synth_ycbv": {"ours-serial": {}}}}, r"datasets.synth_ycbv: unknown key\(s\) \['ours-serial'\]"),
    ({"datasets": {"synth_ycbv": {"ours": {"heads": {"rpn": {"sigmas": 1}}}}}}, r"unknown key\(s\) \['sigmas'\]"),
    ({"defaults": {"extraction": {"radius": 0.3}}}, r"extraction: unknown key\(s\) \['radius'\]"),
    ({"defaults": {"extraction": {"det_positives": "all"}}},
     r"ours on synth_ycbv: extraction.det_positives must be one of \['iou', 'gt'\], got 'all'"),
    ({"defaults": {"n_B": [2, 0]}}, "n_B must be a positive integer"),
    ({"defaults": {"n_B": [2, 5], "benchmark_n_B": 4}}, "benchmark_n_B 4 is not one of n_B"),
    ({"defaults": {"BS": 0}}, "BS must be a positive integer"),
    ({"defaults": {"heads": {"detection": {"sigma": -1}}}}, "detection.sigma must be a positive number"),
    ({"protocols": "ours"}, "'protocols' must be a list"),
])
def test_bad_configs_name_the_key(config, message):
    with pytest.raises(ValueError, match=message):
        resolve_protocol_config(load_method_config(config), "synth_ycbv", "ours")


def test_bad_files_are_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="method config .*missing.yaml does not exist"):
        load_method_config(tmp_path / "missing.yaml")
    broken = tmp_path / "broken.yaml"
    broken.write_text("defaults: {BS: [\n")
    with pytest.raises(ValueError, match="broken.yaml: not valid YAML"):
        load_method_config(broken)
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text("- 1\n- 2\n")
    with pytest.raises(ValueError, match="wrong.yaml: expected a mapping"):
        load_method_config(wrong)
