"""What report.md says of its verdicts: "n = 1" beside each that rests on one trial, "partial" as
such, stand-ins deciding nothing, and which timings ran on a loaded machine."""

from fastsegm.provenance import RunMeta
from fastsegm.reporting.claims import NOT_RUN, PARTIAL
from fastsegm.reporting.report import build_report
from fastsegm.timing import timing_row, write_timing_csv
from reporting_fakes import metrics_file, paper_methods, tables_of

BASE = RunMeta(run="tiny", dataset="synth_ycbv", seed=0, shuffle=True, trial=0)


def _one_trial(root, ours_n_B=10, loaded=False):
    """One trial of Ours (n_B sweep 2 and `ours_n_B`), output layers and full, with timings."""
    rows = []
    for n_B, segm in ((2, 70.0), (ours_n_B, 80.0)):
        meta = BASE.replace(method="ours", head="falkon", n_B=n_B)
        metrics_file(root, meta, {"mAP50_segm": segm})
        rows += [timing_row(meta, "stage2", 1.0, device="cpu", cpu_seconds=0.9, threads=1),
                 timing_row(meta, "rpn", 10.0, device="cpu", cpu_seconds=2.0 if loaded else 9.5, threads=1)]
    rows.append(timing_row(BASE.replace(method="ours", head="falkon"), "extraction", 20.0, 10, "cpu", 19.0, 1))
    for method, segm, seconds in (("output_layers", 82.0, 1000.0), ("full", 90.0, 3000.0)):
        meta = BASE.replace(method=method)
        metrics_file(root, meta, {"mAP50_segm": segm})
        rows.append(timing_row(meta, "finetune", seconds, 10, "cpu", seconds * 0.95, 1))
        metrics_file(root, meta.replace(budget_s=5.0), {"mAP50_segm": 40.0})
        rows.append(timing_row(meta.replace(budget_s=5.0), "finetune", 5.2, 10, "cpu", 5.0, 1))
    write_timing_csv(root / "timing.csv", rows)
    return tables_of(root)


def test_one_trial_verdicts_say_n_1_and_partial_is_printed(tmp_path):
    report = build_report(_one_trial(tmp_path / "results"), tmp_path / "out", paper_methods(tmp_path, trials=1))
    status = {c.claim: c for c in report.claims}
    assert status["1"].verdict == "holds (n = 1)"
    # Full's highest check has Ours, output layers (and no Serial, O-OS, store features): partial.
    assert status["2"].status == PARTIAL and status["5"].status == PARTIAL
    text = (tmp_path / "out" / "report.md").read_text()
    summary = text.split("## Summary of the claims", 1)[1].split("##", 1)[0]
    assert "| synth_ycbv | holds (n = 1) | partial (n = 1) |" in summary
    claims = text.split("## Claims", 1)[1]
    assert "*partial*: what could be checked holds" in claims and "*n = 1*: the verdict rests on a single trial" in claims
    assert "[holds (n = 1)]" in claims
    rows = (tmp_path / "out" / "claims.csv").read_text().splitlines()
    assert rows[0].split(",")[:4] == ["dataset", "claim", "status", "trials"] and ",1," in rows[1]


def test_a_stand_in_benchmark_row_decides_no_claim(tmp_path):
    """Ours ran n_B 2 and 7, not the paper's 10: the n_B = 7 row fills the tables, no claim uses it."""
    report = build_report(_one_trial(tmp_path / "results", ours_n_B=7), tmp_path / "out",
                          paper_methods(tmp_path, trials=1))
    ours = report.measured.cell("synth_ycbv", "ours")
    assert ours.config["n_B"] == 7 and "stands in" in ours.stand_in
    status = {c.claim: c for c in report.claims}
    assert status["1"].status == NOT_RUN and "ours was not run (n_B = 7 stands in" in status["1"].numbers
    assert "holds" not in {c.status for c in status["2"].checks if "ours" in c.description}


def test_loaded_timings_are_flagged_in_the_report(tmp_path):
    build_report(_one_trial(tmp_path / "results", loaded=True), tmp_path / "out", paper_methods(tmp_path, trials=1))
    text = (tmp_path / "out" / "report.md").read_text()
    timings = text.split("## Timings", 1)[1].split("## Claims", 1)[0]
    assert "A phase is flagged *loaded* when the process ran on a CPU for under 0.5 of its wall time" in timings
    assert "**2 of" in timings and "synth_ycbv ours n_B = 2 rpn (1 of 1 trials)" in timings
    assert "**loaded** (1 of 1 trials)" in timings
    claims = text.split("## Claims", 1)[1]
    assert "loaded: rpn" in claims   # the time a claim compares says it ran loaded
    quiet = tmp_path / "quiet"
    build_report(_one_trial(quiet / "results"), quiet / "out", paper_methods(quiet, trials=1))
    assert "None of the" in (quiet / "out" / "report.md").read_text().split("## Timings", 1)[1]
