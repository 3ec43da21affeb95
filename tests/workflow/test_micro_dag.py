"""The micro DAG, end to end through Snakemake: every rule runs, the report is built, a second
run does nothing, a changed setting or a deleted model re-runs exactly what depends on it, and a
re-run of a training folder reproduces its metrics exactly (determinism on one machine).

The DAG runs once per test session (the `micro_run` fixture of conftest.py).
"""

from __future__ import annotations

import copy
import csv
import re

import yaml

from fastsegm.plan import BASE_VARIANT

from .conftest import MICRO, planned_jobs, snakemake

#: Design documents the repository does not ship: the report must not cite them (built from parts so
#: that this file does not cite them either; tests/test_docs_references.py checks the tracked files).
ABSENT_DOCUMENTS = tuple(name + ".md" for name in ("SPEC", "DESIGN", "DATA_FORMATS", "STYLE"))


def test_every_rule_runs_and_the_report_is_built(micro_run):
    workdir, plan, _ = micro_run
    for path in [*plan.metrics_files(), *plan.timing_files(), *plan.report_files(), plan.results_csv,
                 plan.timings_csv, plan.per_class_csv, plan.provenance]:
        assert (workdir / path).is_file(), path
    rows = list(csv.DictReader((workdir / plan.results_csv).open()))
    assert len(rows) == len(plan.metrics_files())
    assert {r["variant"] for r in rows} >= {"", "no_shuffle", "random_init", "one_epoch"}
    assert any(r["budget_s"] for r in rows)
    stages = {p.name.split(".")[0] for p in (workdir / plan.root / "benchmarks").rglob("*")}
    for stage in ("write_synthetic_data", "materialise_splits", "export_test_gt", "pretrain_feature_model",
                  "make_random_init", "tune_method", "train_method", "finetune_baseline", "predict_models",
                  "evaluate_predictions", "tabulate_results", "render_report"):
        assert stage in stages, stage
    report = (workdir / plan.figures / "report.md").read_text()
    assert "## Claims" in report and not any(name in report for name in ABSENT_DOCUMENTS)
    # The pre-training curve: the training windows and, at the end, the validation losses.
    curve = list(csv.DictReader((workdir / plan.pretrain_curve).open()))
    assert {r["split"] for r in curve} == {"train", "val"} and "## Pre-training" in report


def test_a_second_run_does_nothing(micro_run):
    workdir, _, _ = micro_run
    assert planned_jobs(workdir, "--configfile", MICRO) == {}


def test_changing_one_methods_setting_reruns_that_method_and_the_report(micro_run):
    workdir, _, _ = micro_run
    config = yaml.safe_load((workdir / MICRO).read_text())
    changed = copy.deepcopy(config)
    changed["methods"]["oos"]["settings"] = {"heads": {"detection": {"sigma": 30}}}
    (workdir / "changed.yaml").write_text(yaml.safe_dump(changed, sort_keys=False))  # keep the table order
    jobs = planned_jobs(workdir, "--configfile", "changed.yaml")
    trials = config["trials"]
    expected = {"write_method_settings": 1, "train_method_synth_ycbv_oos_base": trials,
                "predict_models_synth_ycbv_oos": 1, "evaluate_predictions_synth_ycbv_oos_base": trials,
                "tabulate_results": 1, "render_report": 1, "all": 1}
    # The provenance records the whole config, so it is written again (and only it besides).
    assert {k: v for k, v in jobs.items() if k != "write_provenance"} == expected


def test_deleting_one_model_reruns_only_what_reads_it_and_reproduces_its_metrics(micro_run):
    workdir, plan, _ = micro_run
    trials = plan.trials_of(BASE_VARIANT)
    runs = [plan.training_run("synth_ycbv", "ours", BASE_VARIANT, t) for t in range(trials)]
    before = {path: (workdir / path).read_text() for run in runs for path in run.metrics_files()}
    (workdir / runs[0].model_files()[0]).unlink()
    jobs = planned_jobs(workdir, "--configfile", MICRO)
    # The training of that trial re-runs, and the method's prediction job (it predicts all its
    # variants and trials together), so every evaluation of the method does too, and the contact
    # sheet, which draws the first trial's predictions.
    evaluations = {f"evaluate_predictions_synth_ycbv_ours_{variant}": plan.trials_of(variant, "ours")
                   for variant in plan.variants_of("ours", "synth_ycbv")}
    assert "ours" in plan.config["contact_sheet"]
    assert jobs == {"train_method_synth_ycbv_ours_base": 1, "predict_models_synth_ycbv_ours": 1,
                    **evaluations, "draw_contact_sheet_synth_ycbv": 1, "tabulate_results": 1,
                    "render_report": 1, "all": 1}
    snakemake(workdir, "--configfile", MICRO)
    after = {path: (workdir / path).read_text() for path in before}
    assert after == before  # same seed, same threads: the same metrics to the last digit


def test_a_bad_config_stops_before_any_job_naming_the_key(micro_run):
    workdir, _, _ = micro_run
    config = yaml.safe_load((workdir / MICRO).read_text())
    config["trials"] = "two"
    (workdir / "bad.yaml").write_text(yaml.safe_dump(config))
    done = snakemake(workdir, "-n", "--configfile", "bad.yaml", check=False)
    assert done.returncode != 0
    message = done.stdout + done.stderr
    assert "config key trials: 'two' is not of type 'integer'" in message
    assert "Traceback" not in message


def test_the_paper_config_dry_runs_and_names_a_missing_root(micro_run, tmp_path):
    workdir, _, _ = micro_run
    done = snakemake(workdir, "-n", "--configfile", "workflow/config/paper.yaml", check=False)
    assert done.returncode != 0 and "Traceback" not in done.stdout + done.stderr
    assert re.search(r"datasets\.ycbv\.root is not set.*README\.md", done.stdout + done.stderr)
    weights = tmp_path / "coco.pth"
    weights.write_bytes(b"")
    for name in ("ycbv", "ho3d"):
        (tmp_path / name).mkdir()
    done = snakemake(workdir, "-n", "--configfile", "workflow/config/paper.yaml", "--config",
                     f"ycbv_root={tmp_path / 'ycbv'}", f"ho3d_root={tmp_path / 'ho3d'}", f"coco_weights={weights}")
    assert "import_feature_model" in done.stdout and "render_report" in done.stdout
    # The robot's setting runs at paper scale too; masks from depth on HO-3D only.
    assert "train_from_stream_ho3d_ours_stream" in done.stdout and "derive_depth_masks" in done.stdout
    assert "train_method_ho3d_ours_depth_masks" in done.stdout and "ycbv_ours_depth_masks" not in done.stdout


def test_the_depth_mask_variant_trains_on_the_depth_copy_and_scores_on_the_true_masks(micro_run, tmp_path):
    workdir, _, _ = micro_run
    config = yaml.safe_load((workdir / MICRO).read_text())
    config["target_datasets"] = ["synth_ho3d"]
    (workdir / "ho3d.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    done = snakemake(workdir, "-n", "-p", "--configfile", "ho3d.yaml")
    commands = done.stdout
    assert "fastsegm depth-masks --dataset synth_ho3d --root results/micro/data/synth_ho3d" \
           " --out results/micro/data/depth_masks/synth_ho3d" in commands
    train = next(line for line in commands.splitlines() if "--variant depth_masks" in line)
    assert "--root results/micro/data/depth_masks/synth_ho3d " in train
    predict = next(line for line in commands.splitlines() if "fastsegm predict" in line and "ours/depth_masks" in line)
    assert "--root results/micro/data/synth_ho3d " in predict
    report = next(line for line in commands.splitlines() if "fastsegm report" in line)
    assert "--depth-masks results/micro/data/depth_masks/synth_ho3d/depth_masks.json" in report
