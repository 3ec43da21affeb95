"""`fastsegm report` end to end, from the tidy tables of result files made from the paper's numbers."""

import json

import pytest

from fastsegm.cli import main
from fastsegm.reporting.claims import HOLDS, NOT_RUN, PARTIAL
from fastsegm.reporting.published import load_published
from fastsegm.reporting.report import build_report
from fastsegm.reporting.tidy import load_tables, tabulate
from reporting_fakes import paper_methods, write_methods, write_published_results

#: Design documents the repository does not ship: the report must not cite them (built from parts so
#: that this file does not cite them either; tests/test_docs_references.py checks the tracked files).
ABSENT_DOCUMENTS = tuple(name + ".md" for name in ("SPEC", "DESIGN", "DATA_FORMATS", "STYLE"))
SECTIONS = ("# fastsegm report: run paperfake", "## Summary of the claims", "## Inputs", "## Tables",
            "## Figures", "## Timings", "## Claims", "## Provenance")


@pytest.fixture(scope="module")
def paper_report(tmp_path_factory):
    root = tmp_path_factory.mktemp("e2e")
    results = write_published_results(root / "results", load_published(), {"ycbv": "ycbv", "ho3d": "ho3d"},
                                      drop=[("ho3d", "oos", None, 1)], per_class=True)
    (results / "provenance.json").write_text(json.dumps({
        "config": {"run": "paperfake", "trials": 3}, "seed": 0, "git_revision": "0123abc",
        "versions": {"torch": "2.x", "numpy": "1.x"}, "device": "cpu:test", "host": "h",
        "date": "2024-05-01T00:00:00+00:00"}))
    tables = root / "tables"
    tabulate(sorted((results / "metrics").glob("*.json")), [results / "timings" / "all.csv"],
             tables / "results.csv", tables / "timings.csv")
    collected = load_tables(tables / "results.csv", tables / "timings.csv", [results / "provenance.json"],
                            per_class_csv=tables / "per_class.csv")
    methods = paper_methods(root, trials=3)
    report = build_report(collected, root / "out", methods, run="paperfake")
    return report, root


def test_report_on_the_papers_numbers_finds_claims_1_to_5_holding(paper_report):
    report, _ = paper_report
    status = {(c.dataset, c.claim): c for c in report.claims}
    for dataset in ("ycbv", "ho3d"):
        for claim_id in ("1", "3", "4"):
            assert status[(dataset, claim_id)].status == HOLDS, status[(dataset, claim_id)].numbers
        # The paper reports no store-features mAP and reads the stream setting off full alone: what
        # it reports holds, and the rest is undecided, never held.
        assert status[(dataset, "2")].status == PARTIAL, status[(dataset, "2")].numbers
        six = status[(dataset, "6")]
        assert [c.status for c in six.checks] == [HOLDS, HOLDS, NOT_RUN] and six.status == PARTIAL
        assert status[(dataset, "7")].status == NOT_RUN
    assert status[("ycbv", "5")].status == PARTIAL, status[("ycbv", "5")].numbers
    # Ours' benchmark row is the paper's n_B out of the sweep, with the paper's mean and std.
    ours = report.measured.cell("ycbv", "ours")
    assert ours.config["n_B"] == 10 and "the paper's setting" in ours.note
    assert ours.stat("mAP50_segm").mean == pytest.approx(83.06)
    assert ours.stat("mAP50_segm").std == pytest.approx(0.92)
    assert ours.stat("train_time_s").mean == pytest.approx(833.0)


def test_report_md_has_every_section_table_figure_and_flag(paper_report):
    report, root = paper_report
    text = (root / "out" / "report.md").read_text()
    for section in SECTIONS:
        assert section in text, section
    assert not any(name in text for name in ABSENT_DOCUMENTS)
    assert "- scoring (docs/evaluation.md): PASCAL VOC 2007 11-point mAP; AP convention not recorded" in text
    assert "COCO cross-check: pycocotools' AP at IoU 0.5 / 0.7" in text
    for table in report.tables:
        assert f"(tables/{table.name}.csv)" in text and (root / "out" / "tables" / f"{table.name}.tex").exists()
    names = {t.name for t in report.tables}
    for stem in ("tab1_benchmark_ycbv", "tab2_benchmark_ho3d", "tab3_rpn_adaptation_ycbv",
                 "tab4_rpn_adaptation_ho3d", "tab5_ours_vs_serial_ycbv", "tab6_ours_vs_serial_ho3d",
                 "tabC1_shuffling_ycbv", "tabC2_shuffling_ho3d", "stream_ycbv", "all_methods_ho3d"):
        assert stem in names
    assert "![mAPs vs time after acquisition, ycbv](figures/tradeoff_ycbv.png)" in text
    for ext in ("png", "pdf", "csv"):
        assert (root / "out" / "figures" / f"tradeoff_ycbv.{ext}").stat().st_size > 0
    for name in ("phases", "extraction_fps", "time_after_acquisition"):
        assert (root / "out" / "timings" / f"{name}.csv").exists()
    assert "ho3d oos (n_B = 15): 2 of 3 (missing trial 1)" in text
    assert "0123abc" in text and "cpu:test" in text and "trials: 3" in text and "| torch | 2.x |" in text
    assert "expected trials per configuration: 3 (the methods file" in text
    assert "83.06 ± 0.92 (n=3)" in text and "13m 53s" in text
    assert "| ours | Ours | protocol ours | falkon | ours |" in text
    assert (root / "out" / "claims.csv").read_text().count("\n") > 14
    # Colours come from the methods file, with the labels, into the figure's data.
    figure_data = (root / "out" / "figures" / "tradeoff_ycbv.csv").read_text()
    assert "tab:blue" in figure_data and "Mask R-CNN (full)" in figure_data


def test_timings_give_after_acquisition_and_fps(paper_report):
    _, root = paper_report
    rows = (root / "out" / "timings" / "time_after_acquisition.csv").read_text().splitlines()
    header = rows[0].split(",")
    stream = [dict(zip(header, r.split(","))) for r in rows[1:]]
    point = next(r for r in stream if r["dataset"] == "ycbv" and r["method"] == "ours" and r["n_B"] == "2")
    assert float(point["after_acquisition_s_mean"]) == pytest.approx(20.0)
    assert float(point["train_time_s_mean"]) == pytest.approx(20.0 + 0.6 * 833.0)
    fps = (root / "out" / "timings" / "extraction_fps.csv").read_text()
    assert "14.7" in fps


def test_cli_report_from_the_tables_and_its_errors(paper_report, tmp_path, capsys):
    _, root = paper_report
    out, tables = tmp_path / "cli", root / "tables"
    methods = write_methods(tmp_path / "m.yaml", trials=3)
    base = ["report", "--results-csv", str(tables / "results.csv"), "--timings-csv", str(tables / "timings.csv"),
            "--methods", str(methods), "--out", str(out)]
    assert main(base + ["--trials", "4"]) == 0
    assert "claims:" in capsys.readouterr().out
    text = (out / "report.md").read_text()
    assert "expected trials per configuration: 4 (given on the command line)" in text
    assert "3 of 4 (missing trial 3)" in text
    assert "No provenance record" in text
    assert main(base[:2] + [str(tmp_path / "absent.csv")] + base[3:]) == 2
    assert "absent.csv does not exist" in capsys.readouterr().err
    assert main(base + ["--run", "other"]) == 2
    assert "no metrics file of run 'other'" in capsys.readouterr().err
    assert main(["report", "--results-csv", str(tables / "results.csv"), "--methods", str(methods),
                 "--out", str(out)]) == 2
    assert "give --results-csv and --timings-csv" in capsys.readouterr().err
    assert main(base + ["--results", str(root / "results")]) == 2
    assert "not both" in capsys.readouterr().err
    with pytest.raises(SystemExit):   # the old flag is gone: benchmark_n_B lives in the methods file
        main(base + ["--n-B", "ours=2"])


def test_cli_report_from_a_results_folder_still_works(paper_report, tmp_path):
    _, root = paper_report
    methods = write_methods(tmp_path / "m.yaml", methods=None)
    assert main(["-q", "report", "--results", str(root / "results"), "--methods", str(methods),
                 "--out", str(tmp_path / "legacy"), "--run", "paperfake"]) == 0
    text = (tmp_path / "legacy" / "report.md").read_text()
    assert "expected trials per configuration: 3 (the run's config (provenance))" in text
    assert "83.06 ± 0.92 (n=3)" in text


def test_benchmark_n_B_of_the_methods_file_picks_the_row(paper_report, tmp_path):
    report, root = paper_report
    methods = paper_methods(tmp_path, methods=[{"name": "ours", "kind": "protocol", "protocol": "ours",
                                                "benchmark_n_B": {"ycbv": 2}}],
                            variants={"no_shuffle": ["ours"]})
    again = build_report(load_tables(root / "tables" / "results.csv", root / "tables" / "timings.csv"),
                         tmp_path / "out", methods)
    ours = again.measured.cell("ycbv", "ours")
    assert ours.config["n_B"] == 2 and "the methods file's benchmark_n_B" in ours.note
    assert ours.stat("mAP50_segm").mean == pytest.approx(82.2)
    # Methods absent from the file still show, after the listed ones, labelled by their names.
    all_methods = next(t for t in again.tables if t.name == "all_methods_ycbv")
    assert all_methods.rows[0][0] == "ours" and [r["row"] for r in all_methods.records][2] == "ours@no_shuffle"


def test_report_of_a_single_run_without_timings_or_curves(tmp_path):
    from fastsegm.provenance import RunMeta
    from reporting_fakes import metrics_file, tables_of

    metrics_file(tmp_path / "results", RunMeta(run="micro", dataset="synth_ycbv", method="ours", trial=0, n_B=3),
                 {"mAP50_segm": 12.5})
    report = build_report(tables_of(tmp_path / "results"), tmp_path / "out", paper_methods(tmp_path))
    text = (tmp_path / "out" / "report.md").read_text()
    assert {c.status for c in report.claims} == {NOT_RUN}
    assert "No trade-off curve" in text and "No timing rows." in text
    assert "No provenance record" in text
    assert ("| **Ours** | this run | 1 | 12.50 ± 0.00 (n=1) | 12.50 ± 0.00 (n=1) | 12.50 ± 0.00 (n=1) "
            "| 12.50 ± 0.00 (n=1) | — | — |") in text
    # Configured cells that were not run are rows with '—', so what is missing shows.
    assert "| Ours (randomly initialised network) | this run | — |" in text


def test_report_md_shows_every_figure_of_every_dataset(paper_report):
    import csv

    report, root = paper_report
    text = (root / "out" / "report.md").read_text()
    # ho3d has no trade-off curve (the paper gives no stream point there, so Ours has one n_B).
    for dataset, kinds in (("ycbv", ("tradeoff", "pr", "per_class", "phases")), ("ho3d", ("pr", "per_class", "phases"))):
        for kind in kinds:
            assert f"(figures/{kind}_{dataset}.png)" in text, (kind, dataset)
            for ext in ("png", "pdf", "csv"):
                assert (root / "out" / "figures" / f"{kind}_{dataset}.{ext}").stat().st_size > 0
            assert f"figures/{kind}_{dataset}.png" in report.files
    assert "The paper publishes no Train Time by phase" in text and "### Trade-off on ho3d\n\nNo trade-off curve" in text
    pr = list(csv.DictReader((root / "out" / "figures" / "pr_ycbv.csv").open()))
    ours = [r for r in pr if r["cell"] == "ours" and r["key"] == "AP50_segm"]
    assert len(ours) == 11 and float(ours[0]["precision_mean"]) == pytest.approx(83.06)
    phases = list(csv.DictReader((root / "out" / "figures" / "phases_ycbv.csv").open()))
    ours = [r for r in phases if r["cell"] == "ours"]
    assert sum(float(r["seconds_mean"]) for r in ours) == pytest.approx(833.0)
    latex = (root / "out" / "tables" / "tab1_benchmark_ycbv.tex").read_text()
    assert r"\toprule" in latex and r"$83.06 \pm 0.92$" in latex


def test_the_pre_training_section_shows_the_curve_and_its_plateau(tmp_path):
    from fastsegm.models.pretrain_curve import write_curve_csv
    from fastsegm.provenance import RunMeta
    from reporting_fakes import metrics_file, tables_of

    metrics_file(tmp_path / "results", RunMeta(run="micro", dataset="synth_ycbv", method="ours", trial=0, n_B=3),
                 {"mAP50_segm": 12.5})
    curve = tmp_path / "pretrain_curve.csv"
    # Validation 1.2 at step 150, 1.0 at step 200 (a 16.7 % fall): still falling.
    write_curve_csv(curve, {"losses": [{"iteration": 10 * (i + 1), "loss": 2.0 - 0.005 * i} for i in range(20)],
                            "val_curve": [{"iteration": 100, "loss": 1.5}, {"iteration": 150, "loss": 1.2},
                                          {"iteration": 200, "loss": 1.0}]})
    report = build_report(tables_of(tmp_path / "results"), tmp_path / "out", paper_methods(tmp_path),
                          pretrain_curve=curve)
    text = (tmp_path / "out" / "report.md").read_text()
    assert "## Pre-training" in text and "![pre-training curve](figures/pretrain_curve.png)" in text
    assert "- val loss 1.200 at step 150 -> 1.000 at step 200 (+16.7 % fall over the last 25 % of the steps): " \
           "still falling" in text
    assert "figures/pretrain_curve.png" in report.files and (tmp_path / "out" / "figures" / "pretrain_curve.png").is_file()
    # An imported network has no curve: the section says so.
    build_report(tables_of(tmp_path / "results"), tmp_path / "imported", paper_methods(tmp_path))
    assert "No pre-training curve: the FEATURE-TASK network was imported" in (tmp_path / "imported" / "report.md").read_text()
