"""The spread target's plan: one run per pre-training seed, named per seed, never in `rule all`."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from fastsegm.plan import Plan, PlanError

CONFIG_DIR = Path(__file__).resolve().parents[2] / "workflow" / "config"


def _config(name: str) -> dict:
    return yaml.safe_load((CONFIG_DIR / f"{name}.yaml").read_text())


@pytest.fixture(scope="module")
def tiny() -> Plan:
    return Plan(_config("default"))


def test_the_tiny_spread_is_the_run_itself_and_a_run_per_other_seed(tiny):
    spread = tiny.spread
    assert spread.seeds == [0, 1, 2] and spread.several
    # Seed 0 is the run's own pre-training seed: the run itself, no module.
    assert spread.own_seed == 0 and spread.module_seeds == [1, 2]
    assert spread.seed_plans[0] is tiny and spread.run_name(0) == "tiny"
    assert spread.results_files() == ["results/tiny/results.csv", "results/tiny_p1/results.csv",
                                      "results/tiny_p2/results.csv"]
    assert spread.claims_files() == ["paper_figures/tiny/claims.csv", "paper_figures/tiny_p1/claims.csv",
                                     "paper_figures/tiny_p2/claims.csv"]
    assert (spread.csv, spread.md, spread.claims_csv) == (
        "results/tiny/spread.csv", "results/tiny/spread.md", "results/tiny/spread_claims.csv")
    with pytest.raises(PlanError, match="seed 0 is the run's own pre-training seed"):
        spread.seed_config(0)
    for seed in (1, 2):
        plan = spread.seed_plans[seed]
        assert plan.run == f"tiny_p{seed}" and plan.config["pretrain"]["seed"] == seed
        assert plan.feature_model == f"results/tiny_p{seed}/models/feature_model.pt"
        # The methods and variants that decide claims 1-7; not the other heads, the random-init
        # control or the depth masks. The methods' tuning is kept.
        assert list(plan.methods) == ["ours", "ours_serial", "oos", "full", "output_layers", "store_features"]
        assert {run.variant for run in plan.training_runs} == {"base", "no_shuffle", "budgets", "stream",
                                                               "incremental"}
        assert {run.method for run in plan.training_runs if run.variant == "budgets"} == {
            "full", "output_layers", "store_features"}
        assert plan.config["tuning"]["methods"] == ["ours", "ours_serial", "oos"]
        assert all(run.folder.startswith(f"results/tiny_p{seed}/") for run in plan.training_runs)
        # A seed's run is a single-seed run: its own Snakefile declares no modules.
        assert not plan.spread.several and plan.spread.results_files() == [plan.results_csv]
        assert plan.spread.module_seeds == [] and plan.spread.claims_files() == []
    # Everything but the run name and the pre-training seed is the tiny run's.
    seed1 = spread.seed_plans[1]
    assert seed1.method_settings("synth_ycbv", "full") == tiny.method_settings("synth_ycbv", "full")
    assert seed1.config["trials"] == tiny.config["trials"] and seed1.config["seed"] == tiny.config["seed"]


def test_seeds_without_the_runs_own_are_all_runs_of_their_own():
    config = _config("default")
    config["spread"]["pretrain_seeds"] = [3, 4]
    spread = Plan(config).spread
    assert spread.module_seeds == [3, 4]
    assert spread.results_files() == ["results/tiny_p3/results.csv", "results/tiny_p4/results.csv"]


def test_the_spread_is_not_part_of_rule_all_and_leaves_it_unchanged(tiny):
    targets = tiny.all_targets()
    assert tiny.spread.csv not in targets and tiny.spread.md not in targets
    assert not any(path.startswith("results/tiny_p") for path in targets)
    without = _config("default")
    del without["spread"]
    assert Plan(without).all_targets() == targets


def test_one_seed_reads_the_run_itself():
    micro = Plan(_config("micro"))
    assert micro.spread.seeds == [micro.config["pretrain"]["seed"]] and not micro.spread.several
    assert micro.spread.results_files() == [micro.results_csv] and micro.spread.claims_files() == []
    assert micro.spread.module_seeds == [] and micro.spread.run_name(micro.spread.seeds[0]) == micro.run
    assert micro.spread.csv == f"{micro.root}/spread.csv"


def test_null_methods_and_variants_are_every_one():
    config = _config("default")
    config["spread"] = {"pretrain_seeds": [3, 4]}
    plan = Plan(config).spread.seed_plans[4]
    assert plan.run == "tiny_p4" and list(plan.methods) == list(config["methods"])
    assert {run.variant for run in plan.training_runs} == {"base", "no_shuffle", "random_init", "incremental", "stream",
                                                           "depth_masks", "budgets"}


def test_a_seeds_run_keeps_only_its_methods_wherever_the_config_names_methods():
    # The tiny contact sheet draws ours and full; a spread of Ours alone must not hand its seeds'
    # runs a contact sheet (or tuning, or variants) naming a method they do not have.
    config = _config("default")
    config["spread"]["methods"] = ["ours"]
    config["spread"]["variants"] = ["no_shuffle", "stream"]
    plan = Plan(config).spread.seed_plans[1]
    assert list(plan.methods) == ["ours"] and plan.config["contact_sheet"] == ["ours"]
    assert plan.config["tuning"]["methods"] == ["ours"]
    assert {(run.method, run.variant) for run in plan.training_runs} == {
        ("ours", "base"), ("ours", "no_shuffle"), ("ours", "stream")}


@pytest.mark.parametrize("spread, key", [
    ({"pretrain_seeds": [0, 0]}, "spread.pretrain_seeds"),
    ({"pretrain_seeds": []}, "spread.pretrain_seeds"),
    ({"pretrain_seeds": ["0"]}, "spread.pretrain_seeds.0"),
    ({"methods": ["ours", "ourz"]}, "spread.methods"),
    ({"variants": ["budget"]}, "spread.variants.0"),
    ({"seeds": [0, 1]}, "spread"),
])
def test_bad_spread_keys_are_named(spread, key):
    config = copy.deepcopy(_config("default"))
    config["spread"] = spread
    with pytest.raises(PlanError, match=f"config key {key}[:. ]"):
        Plan(config)


def test_several_seeds_need_the_network_pre_trained_in_the_dag():
    config = _config("default")
    config["coco_weights"] = "/w/coco.pth"
    with pytest.raises(PlanError, match="spread.pretrain_seeds: several pre-training seeds need"):
        Plan(config)
    config["spread"]["pretrain_seeds"] = [5]
    assert Plan(config).spread.results_files() == ["results/tiny/results.csv"]
