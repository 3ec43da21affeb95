"""`snakemake -n spread` on the tiny config: the per-seed jobs (a dry run: nothing executes)."""

from __future__ import annotations

import csv

from .conftest import copy_workflow, planned_jobs


def test_the_spread_target_plans_a_pretraining_per_other_seed(tmp_path):
    workdir = copy_workflow(tmp_path / "spread")
    jobs = planned_jobs(workdir, "spread")
    for seed in (1, 2):
        assert jobs[f"pretrain_seed{seed}_pretrain_feature_model"] == 1
        assert jobs[f"pretrain_seed{seed}_tabulate_results"] == 1
        assert jobs[f"pretrain_seed{seed}_render_report"] == 1  # its claims.csv
        assert jobs[f"pretrain_seed{seed}_train_method_synth_ycbv_ours_base"] == 3
        assert jobs[f"pretrain_seed{seed}_train_method_synth_ycbv_oos_base"] == 3
        assert jobs[f"pretrain_seed{seed}_finetune_baseline_synth_ho3d_full_base"] == 3
        # The variants of claims 5-7, not those that decide no claim.
        assert jobs[f"pretrain_seed{seed}_finetune_baseline_synth_ycbv_full_no_shuffle"] == 3
        assert jobs[f"pretrain_seed{seed}_finetune_baseline_synth_ho3d_store_features_budgets"] == 1
        assert jobs[f"pretrain_seed{seed}_train_from_stream_synth_ycbv_ours_stream"] == 3
        assert jobs[f"pretrain_seed{seed}_teach_incrementally_synth_ho3d_ours_incremental"] == 1
        assert not [name for name in jobs if name.startswith(f"pretrain_seed{seed}_")
                    and ("random_init" in name or "depth" in name or "ridge" in name or "memory_bank" in name)]
    assert jobs["spread"] == 1
    # Seed 0 is the tiny run itself: its own jobs (rule all's, before its report), no module of its own.
    assert not [name for name in jobs if name.startswith("pretrain_seed0_")]
    assert jobs["pretrain_feature_model"] == 1 and jobs["render_report"] == 1
    assert jobs["finetune_baseline_synth_ycbv_store_features_base"] == 1
    assert not (workdir / "results").exists()


def test_a_single_seed_spread_reads_the_run_itself(micro_run):
    """The micro config has no spread section: `spread` is one job over the run's results.csv."""
    from .conftest import MICRO, snakemake

    workdir, plan, _ = micro_run
    # The target before --configfile, which takes every word after it as a config file.
    assert planned_jobs(workdir, "spread", "--configfile", MICRO) == {"spread": 1}
    try:
        snakemake(workdir, "spread", "--configfile", MICRO)
        _check_single_seed_spread(workdir, plan)
    finally:
        # The run is shared (conftest.micro_run): leave it as `rule all` made it, which is what
        # the SLURM test compares its own run with.
        for name in (plan.spread.csv, plan.spread.md):
            (workdir / name).unlink(missing_ok=True)
    # The spread is not part of `rule all`: the run is still complete.
    assert planned_jobs(workdir, "--configfile", MICRO) == {}


def _check_single_seed_spread(workdir, plan):
    rows = list(csv.DictReader((workdir / plan.spread.csv).open()))
    results = list(csv.DictReader((workdir / plan.results_csv).open()))
    # One row per configuration (a results row less its trial) and mAP, every one from seed 0 alone.
    configurations = {(r["dataset"], r["method"], r["variant"], r["model"]) for r in results}
    assert len(rows) == 4 * len(configurations) and {r["n_seeds"] for r in rows} == {"1"}
    assert all(r["std_across_seeds"] == "" for r in rows)
    assert "## synth_ycbv" in (workdir / plan.spread.md).read_text()
