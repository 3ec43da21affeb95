"""fastsegm.plan: the config schema (types, unknown keys, defaults), the grid and its file names."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import pytest
import yaml

from fastsegm.plan import BASE_VARIANT, Plan, PlanError, check_config

CONFIG_DIR = Path(__file__).resolve().parents[2] / "workflow" / "config"


def _config(name: str) -> dict:
    return yaml.safe_load((CONFIG_DIR / f"{name}.yaml").read_text())


@pytest.fixture(scope="module")
def tiny() -> Plan:
    return Plan(_config("default"))


def test_every_shipped_config_is_valid():
    for name in ("default", "micro"):
        Plan(_config(name))
    paper = _config("paper")
    Plan({**paper, "ycbv_root": "/d/ycbv", "ho3d_root": "/d/ho3d", "coco_weights": "/w/coco.pth"})


def test_defaults_fill_missing_keys():
    filled = check_config({"run": "x"})
    assert filled["trials"] == 3 and filled["threads"]["train"] == 1
    assert filled["synthetic"] == {"enabled": True, "scale": "tiny", "seed": 0}
    assert list(filled["methods"])[:3] == ["ours", "ours_serial", "oos"]


@pytest.mark.parametrize("change, key", [
    ({"trials": 0}, "trials"),
    ({"trials": "3"}, "trials"),
    ({"trails": 3}, "(top level)"),
    ({"methods": {"ours": {"protocol": "ours", "heads": "falkon"}}}, "methods.ours"),
    ({"methods": {"full": {"baseline": "full", "head": "falkon"}}}, "methods.full"),
    ({"methods": {"x": {"baseline": "fulll"}}}, "methods.x.baseline"),
    ({"protocol_settings": {"defaults": {"BS": 2.5}}}, "protocol_settings.defaults.BS"),
    ({"protocol_settings": {"defaults": {"heads": {"rpn": {"sigma": -1}}}}},
     "protocol_settings.defaults.heads.rpn.sigma"),
    ({"baseline_settings": {"lr": "1e-3"}}, "baseline_settings.lr"),
    ({"baseline_settings": {"hflip": False}}, "baseline_settings"),
    ({"baseline_settings": {"bias_lr_factor": 0}}, "baseline_settings.bias_lr_factor"),
    ({"baseline_settings": {"bias_weight_decay": -1.0}}, "baseline_settings.bias_weight_decay"),
    ({"baseline_settings": {"rpn_pre_nms_top_n_train": 0}}, "baseline_settings.rpn_pre_nms_top_n_train"),
    ({"baseline_settings": {"rpn_post_nms_top_n_train": 2.5}}, "baseline_settings.rpn_post_nms_top_n_train"),
    ({"baseline_settings": {"box_nms_thresh": 1.5}}, "baseline_settings.box_nms_thresh"),
    ({"methods": {"full": {"baseline": "full", "settings": {"box_nms_thresh": "0.3"}}}},
     "methods.full.settings.box_nms_thresh"),
    ({"protocol_settings": {"defaults": {"extraction": {"det_positives": "GT"}}}},
     "protocol_settings.defaults.extraction.det_positives"),
    ({"pretrain": {"settings": {"hflip": "no"}}}, "pretrain.settings.hflip"),
    ({"methods": {"ours": {"protocol": "ours", "settings": {"heads": {"rpn": {"sigm": 5}}}}}},
     "methods.ours.settings.heads.rpn"),
    ({"methods": {"full": {"baseline": "full", "settings": {"lr": -1}}}}, "methods.full.settings.lr"),
])
def test_a_bad_value_names_its_key(change, key):
    config = {**_config("default"), **change}
    with pytest.raises(PlanError, match=f"config key {re.escape(key)}[ :]"):
        Plan(config)


def test_variants_and_tuning_name_existing_methods():
    with pytest.raises(PlanError, match="variants.no_shuffle: 'ourz'"):
        Plan({**_config("default"), "variants": {"no_shuffle": ["ourz"]}})
    with pytest.raises(PlanError, match="random_init: 'full' is a baseline"):
        Plan({**_config("default"), "variants": {"random_init": ["full"]}})
    with pytest.raises(PlanError, match="tuning.methods"):
        Plan({**_config("default"), "tuning": {"methods": ["full"]}})


def test_the_incremental_variant_teaches_ours_object_by_object():
    with pytest.raises(PlanError, match="variants.incremental: 'oos' is not of protocol ours"):
        Plan({**_config("default"), "variants": {"incremental": ["oos"]}})
    plan = Plan({**_config("default"), "variants": {"incremental": ["ours"]},
                 "variant_trials": {"incremental": 2}})
    runs = [r for r in plan.training_runs if r.variant == "incremental"]
    assert {(r.dataset, r.trial) for r in runs} == {(d, t) for d in plan.targets for t in (0, 1)}
    assert {r.models for r in runs} == {("model_incremental",)}
    assert plan.incremental_files() == [f"{r.folder}/models/incremental.csv" for r in runs]
    assert plan.incremental_targets() == plan.targets
    assert [f for f in plan.report_files() if "incremental_" in f] == [
        f"paper_figures/tiny/figures/incremental_{d}.png" for d in plan.targets]
    # Its model is predicted by the method's own prediction job, beside the batch models.
    ours = next(g for g in plan.prediction_groups() if (g[0].dataset, g[0].method) == ("synth_ycbv", "ours"))
    assert "incremental" in {run.variant for run in ours}


def test_the_stream_variant_trains_ours_from_a_stream():
    for bad, why in (({"oos": None}, "variants.stream: 'oos' is not of protocol ours"),
                     ({"ours_ridge": None}, "variants.stream: 'ours_ridge' has head 'ridge'")):
        with pytest.raises(PlanError, match=why):
            Plan({**_config("default"), "variants": {"stream": list(bad)}})
    plan = Plan({**_config("default"), "variants": {"stream": ["ours"]}, "stream": {"rate_fps": 5}})
    assert plan.config["stream"] == {"rate_fps": 5, "n_B": 2, "queue": 4}  # defaults fill the rest
    runs = [r for r in plan.training_runs if r.variant == "stream"]
    assert {(r.dataset, r.trial) for r in runs} == {(d, t) for d in plan.targets for t in range(3)}
    assert {r.models for r in runs} == {("model_stream",)}
    assert plan.stream_files() == [f"{r.folder}/models/stream.json" for r in runs]
    with pytest.raises(PlanError, match="stream.rate_fps"):
        Plan({**_config("default"), "stream": {"rate_fps": 0}})


def test_the_depth_mask_variant_runs_where_there_is_depth():
    with pytest.raises(PlanError, match="variants.depth_masks: 'full' is a baseline"):
        Plan({**_config("default"), "variants": {"depth_masks": ["full"]}})
    plan = Plan({**_config("default"), "variants": {"depth_masks": ["ours", "oos"]}})
    assert plan.has_depth("synth_ho3d") and not plan.has_depth("synth_ycbv")
    runs = [r for r in plan.training_runs if r.variant == "depth_masks"]
    assert {(r.dataset, r.method) for r in runs} == {("synth_ho3d", "ours"), ("synth_ho3d", "oos")}
    assert {r.models for r in runs if r.method == "ours"} == {("model_nB10",)}
    assert plan.variants_of("ours", "synth_ycbv") == ["base"]
    assert plan.depth_targets() == ["synth_ho3d"]
    assert plan.depth_summaries() == ["results/tiny/data/depth_masks/synth_ho3d/depth_masks.json"]
    with pytest.raises(PlanError, match="no variant 'depth_masks' on synth_ycbv"):
        plan.training_run("synth_ycbv", "ours", "depth_masks", 0)


def test_a_tuned_head_other_than_falkon_needs_its_grid(tiny):
    assert tiny.tuning_grid("memory_bank") == {"top_k": [1, 10]}
    config = _config("default")
    config["tuning"] = {**config["tuning"], "methods": ["ours", "ours_ridge", "ours_memory_bank"],
                        "grids": {"ridge": {"penalty": [1.0]}}}
    with pytest.raises(PlanError, match="tuning.grids.memory_bank is not set"):
        Plan(config)
    config["tuning"]["enabled"] = False  # an untuned run needs no grid
    Plan(config)


def test_paper_config_without_a_root_names_the_key_and_the_readme_section():
    paper = _config("paper")
    with pytest.raises(PlanError, match=r"datasets.ycbv.root is not set.*--config ycbv_root=DIR.*README.md"):
        Plan(paper)
    with pytest.raises(PlanError, match=r"coco_weights is not set.*README.md"):
        Plan({**paper, "ycbv_root": "/d/ycbv", "ho3d_root": "/d/ho3d"})


def test_tiny_grid(tiny):
    runs = tiny.training_runs
    counts = {}
    for run in runs:
        counts[(run.method, run.variant)] = counts.get((run.method, run.variant), 0) + 1
    # Two datasets; three trials of what the claims use, one of the budget curves and the control.
    assert counts[("ours", BASE_VARIANT)] == 6 and counts[("ours", "random_init")] == 2
    assert counts[("full", "no_shuffle")] == 6 and counts[("full", "budgets")] == 2
    assert ("store_features", "no_shuffle") not in counts
    assert counts[("store_features", BASE_VARIANT)] == 2  # its own `trials: 1`, on two datasets
    ours = tiny.training_run("synth_ycbv", "ours", BASE_VARIANT, 1)
    assert ours.models == ("model_nB2", "model_nB5", "model_nB10") and ours.seed == 1
    assert ours.folder == "results/tiny/synth_ycbv/ours/base/trial1"
    assert tiny.training_run("synth_ycbv", "ours_serial", BASE_VARIANT, 0).models == ("model_nB10",)
    assert tiny.training_run("synth_ho3d", "ours", "no_shuffle", 0).models == ("model_nB10",)
    assert tiny.training_run("synth_ycbv", "full", BASE_VARIANT, 0).models == ("model", "one_epoch")
    assert tiny.training_run("synth_ycbv", "full", "budgets", 0).models == (
        "budget_2s", "budget_5s", "budget_10s")
    assert len(set(tiny.metrics_files())) == len(tiny.metrics_files())
    with pytest.raises(PlanError, match="no variant 'random_init'"):
        tiny.training_run("synth_ycbv", "full", "random_init", 0)


def test_one_prediction_job_per_dataset_and_method(tiny):
    groups = tiny.prediction_groups()
    keys = [(group[0].dataset, group[0].method) for group in groups]
    assert len(keys) == len(set(keys)) == len(tiny.targets) * len(tiny.methods)
    assert all({run.dataset for run in g} == {g[0].dataset} and {run.method for run in g} == {g[0].method}
               for g in groups)
    # Every training folder is predicted by exactly one job.
    assert sorted(run.folder for g in groups for run in g) == sorted(run.folder for run in tiny.training_runs)
    ours = next(g for g in groups if (g[0].dataset, g[0].method) == ("synth_ycbv", "ours"))
    assert {run.variant for run in ours} == {BASE_VARIANT, "no_shuffle", "random_init", "incremental", "stream"}


def test_settings_resolve_per_dataset_and_method(tiny):
    ours = json.loads(tiny.settings_json("synth_ycbv", "ours"))["defaults"]
    assert ours["BS"] == 500 and ours["n_B"] == [2, 5, 10] and ours["benchmark_n_B"] == 10
    assert json.loads(tiny.settings_json("synth_ycbv", "oos"))["defaults"]["n_B"] == [10]
    full = json.loads(tiny.settings_json("synth_ycbv", "full"))
    assert full["epochs"] == 2 and "time_budgets" not in full
    assert json.loads(tiny.settings_json("synth_ycbv", "output_layers"))["epochs"] == 4


def test_changing_one_method_changes_only_its_settings(tiny):
    config = copy.deepcopy(_config("default"))
    config["methods"]["oos"]["settings"] = {"heads": {"detection": {"sigma": 40}}}
    config["baseline_settings"]["epochs"]["synth_ho3d"]["full"] = 3
    changed = Plan(config)
    differ = {(d, m) for d in tiny.targets for m in tiny.methods
              if tiny.settings_json(d, m) != changed.settings_json(d, m)}
    assert differ == {("synth_ycbv", "oos"), ("synth_ho3d", "oos"), ("synth_ho3d", "full")}


def test_a_new_head_is_a_row_of_its_own(tiny):
    config = copy.deepcopy(_config("default"))
    config["methods"]["ours_knn"] = {"protocol": "ours", "head": "memory_bank", "label": "Ours (kNN)"}
    plan = Plan(config)
    rows = plan.report_methods()["methods"]
    assert [r["name"] for r in rows][-1] == "ours_knn" and rows[-1]["head"] == "memory_bank"
    assert plan.training_run("synth_ycbv", "ours_knn", BASE_VARIANT, 0).folder.endswith("ours_knn/base/trial0")
    assert plan.head("ours_ridge") == "ridge"
    assert plan.head("full") is None and plan.head("ours") == "falkon"


def test_plan_is_torch_free():
    import subprocess
    import sys

    code = "import sys, fastsegm.plan; sys.exit('torch' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_every_schema_key_is_described():
    from fastsegm.plan import load_schema

    schema = load_schema()
    definitions = schema["$defs"]
    undescribed = []

    def walk(node, where):
        for key, sub in node.get("properties", {}).items():
            target = definitions[sub["$ref"].split("/")[-1]] if "$ref" in sub else sub
            if not (sub.get("description") or target.get("description")):
                undescribed.append(f"{where}.{key}")
            walk(sub, f"{where}.{key}")
        if isinstance(node.get("additionalProperties"), dict):
            walk(node["additionalProperties"], f"{where}.*")

    walk(schema, "config")
    for name, definition in definitions.items():
        walk(definition, f"$defs.{name}")
    assert not undescribed


def test_a_method_name_among_the_protocol_sections_is_refused():
    """protocol_settings.datasets.D is keyed by protocol: a method's name there would be read by no method."""
    config = _config("default")
    config["protocol_settings"]["datasets"]["synth_ycbv"]["ours_ridge"] = {"n_B": [10]}
    with pytest.raises(PlanError, match=r"protocol_settings\.datasets\.synth_ycbv\.ours_ridge: 'ours_ridge' is a "
                                        r"method, not a protocol.*methods\.ours_ridge\.settings"):
        Plan(config)
    # The method's own settings are where its sweep is set.
    tiny = Plan(_config("default"))
    assert tiny.method_settings("synth_ycbv", "ours_ridge")["n_B"] == [10]
    assert tiny.method_settings("synth_ycbv", "ours")["n_B"] == [2, 5, 10]
