"""Joining metrics with timings, and summarising trials into cells and curves."""

import math

import pytest

from fastsegm.provenance import RunMeta
from fastsegm.reporting.cells import Stat, build_results, expected_trials
from fastsegm.reporting.collect import collect
from fastsegm.reporting.runs import join_runs
from fastsegm.timing import timing_row, write_timing_csv
from reporting_fakes import metrics_file

BASE = RunMeta(run="t", dataset="synth_ycbv", method="ours", seed=7, shuffle=True)


def _runs(tmp_path):
    got = collect(tmp_path)
    return join_runs(got.metrics, got.timings)


def test_shared_extraction_joins_every_n_B_and_sums_are_right(tmp_path):
    rows = [timing_row(BASE.replace(trial=0), "extraction", 10.0, 100)]  # n_B empty: the whole sweep
    for n_B, secs in ((2, 1.0), (5, 3.0)):
        meta = BASE.replace(trial=0, n_B=n_B)
        metrics_file(tmp_path, meta, {"mAP50_segm": 40.0 + n_B})
        rows += [timing_row(meta, "rpn", secs), timing_row(meta, "detection", secs)]
    write_timing_csv(tmp_path / "t.csv", rows)
    runs = {r.meta["n_B"]: r for r in _runs(tmp_path)}
    assert runs[2].train_time_s == pytest.approx(12.0) and runs[2].after_acquisition_s == pytest.approx(2.0)
    assert runs[5].train_time_s == pytest.approx(16.0) and runs[5].after_acquisition_s == pytest.approx(6.0)
    assert runs[5].phase_images == {"extraction": 100}


def test_per_budget_row_wins_over_a_run_wide_row(tmp_path):
    meta = RunMeta(run="t", dataset="d", method="full", trial=0, seed=1, shuffle=True)
    metrics_file(tmp_path, meta.replace(budget_s=30.0), {"mAP50_segm": 20.0})
    metrics_file(tmp_path, meta, {"mAP50_segm": 60.0})
    write_timing_csv(tmp_path / "t.csv", [timing_row(meta, "finetune", 300.0),
                                          timing_row(meta.replace(budget_s=30.0), "finetune", 31.0)])
    runs = {r.meta["budget_s"]: r for r in _runs(tmp_path)}
    assert runs[30.0].train_time_s == pytest.approx(31.0)
    assert runs[None].train_time_s == pytest.approx(300.0)


def test_run_without_timing_rows_has_no_time(tmp_path):
    metrics_file(tmp_path, BASE.replace(trial=0, n_B=3), {"mAP50_segm": 40.0})
    (run,) = _runs(tmp_path)
    assert run.train_time_s is None and run.after_acquisition_s is None


def test_duplicate_metrics_and_timing_rows_are_errors(tmp_path):
    meta = BASE.replace(trial=0, n_B=3)
    metrics_file(tmp_path, meta, {"mAP50_segm": 40.0}, name="a.json")
    write_timing_csv(tmp_path / "t1.csv", [timing_row(meta, "rpn", 1.0)])
    write_timing_csv(tmp_path / "t2.csv", [timing_row(meta, "rpn", 1.0)])
    with pytest.raises(ValueError, match=r"t2.csv:2 repeats phase 'rpn' of .*t1.csv:2"):
        _runs(tmp_path)
    (tmp_path / "t2.csv").unlink()
    metrics_file(tmp_path, meta, {"mAP50_segm": 41.0}, name="b.json")
    with pytest.raises(ValueError, match=r"a.json and .*b.json have the same meta"):
        _runs(tmp_path)


def test_equally_specific_rows_for_one_phase_are_an_error(tmp_path):
    meta = BASE.replace(trial=0, n_B=3)
    metrics_file(tmp_path, meta, {"mAP50_segm": 40.0})
    write_timing_csv(tmp_path / "t.csv", [timing_row(meta.replace(n_B=None), "rpn", 1.0),
                                          timing_row(meta.replace(shuffle=None), "rpn", 2.0)])
    with pytest.raises(ValueError, match="equally specific"):
        _runs(tmp_path)


def test_stat_is_population_std():
    stat = Stat.of([1.0, 2.0, 3.0, None])
    assert stat.n == 3 and stat.mean == 2.0 and stat.std == pytest.approx(math.sqrt(2 / 3))
    assert Stat.of([]).mean is None


def _sweep(tmp_path, n_Bs=(2, 5, 10), trials=3, skip=()):
    for trial in range(trials):
        for n_B in n_Bs:
            if (trial, n_B) in skip:
                continue
            metrics_file(tmp_path, BASE.replace(trial=trial, n_B=n_B), {"mAP50_segm": 50.0 + n_B + trial})


def test_missing_trial_is_reported_not_averaged_away(tmp_path):
    _sweep(tmp_path, skip={(2, 10)})
    runs = _runs(tmp_path)
    n, source = expected_trials([], runs)
    assert n == 3 and "most trials" in source
    results = build_results(runs, n, source)
    ours = results.cell("synth_ycbv", "ours")
    assert ours.config["n_B"] == 10 and "largest" in ours.note
    assert "no benchmark n_B is set" in ours.stand_in  # no claim is decided on it
    assert ours.trials == (0, 1) and ours.missing_trials == (2,)
    assert ours.trials_label() == "2 of 3 (missing trial 2)"
    assert ours.stat("mAP50_segm").mean == pytest.approx(60.5) and ours.stat("mAP50_segm").n == 2
    curve = results.curves["synth_ycbv"]["ours"]
    assert [p.config["n_B"] for p in curve] == [2, 5, 10]
    assert [p.n for p in curve] == [3, 3, 2]


def test_benchmark_n_B_is_the_preferred_one_when_it_was_run(tmp_path):
    _sweep(tmp_path)
    runs = _runs(tmp_path)
    results = build_results(runs, 3, "", {"synth_ycbv": {"ours": (5, "the methods file's benchmark_n_B")}})
    ours = results.cell("synth_ycbv", "ours")
    assert ours.config["n_B"] == 5 and "the methods file's benchmark_n_B" in ours.note
    assert ours.stat("mAP50_segm").mean == pytest.approx(56.0) and ours.stand_in == ""
    # Preferred but not run: the largest fills the row, marked as a stand-in, and the note says so.
    results = build_results(runs, 3, "", {"synth_ycbv": {"ours": (7, "the paper's setting")}})
    ours = results.cell("synth_ycbv", "ours")
    assert ours.config["n_B"] == 10 and "the paper's setting gives n_B = 7, not run" in ours.note
    assert ours.stand_in == ours.note and "stands in" in ours.stand_in
    # One n_B run, not the benchmark one: a stand-in too (the paper's 10, say, against a run at 2).
    single = build_results([r for r in runs if r.meta["n_B"] == 2], 3, "",
                           {"synth_ycbv": {"ours": (10, "the paper's setting")}}).cell("synth_ycbv", "ours")
    assert single.config["n_B"] == 2 and "the only n_B run; the paper's setting gives n_B = 10" in single.stand_in


def test_head_is_part_of_the_join(tmp_path):
    ridge = BASE.replace(method="ours_ridge", head="ridge", trial=0, n_B=3)
    metrics_file(tmp_path, ridge, {"mAP50_segm": 40.0})
    write_timing_csv(tmp_path / "t.csv", [timing_row(ridge, "rpn", 1.0),
                                          timing_row(ridge.replace(head=None, n_B=None), "extraction", 5.0),
                                          timing_row(ridge.replace(head="falkon"), "detection", 9.0)])
    (run,) = _runs(tmp_path)
    assert run.meta["head"] == "ridge" and run.phases == {"rpn": 1.0, "extraction": 5.0}


def test_expected_trials_from_config_or_override(tmp_path):
    _sweep(tmp_path, trials=2)
    runs = _runs(tmp_path)
    assert expected_trials([{"config": {"trials": 3}}], runs) == (3, "the run's config (provenance)")
    assert expected_trials([{"config": {"ours": {"seeds": [1, 2, 3, 4]}}}], runs)[0] == 4
    assert expected_trials([], runs, override=5) == (5, "given on the command line")
    with pytest.raises(ValueError, match="--trials must be >= 1"):
        expected_trials([], runs, override=0)
    results = build_results(runs, 3, "")
    assert results.cell("synth_ycbv", "ours").trials_label() == "2 of 3 (missing trial 2)"


def test_baseline_cells_budget_curve_and_ablation_names(tmp_path):
    meta = RunMeta(run="t", dataset="d", method="full", seed=1, shuffle=True)
    for trial in range(2):
        m = meta.replace(trial=trial)
        metrics_file(tmp_path, m, {"mAP50_segm": 90.0})
        for budget, value in ((10.0, 20.0), (60.0, 70.0)):
            metrics_file(tmp_path, m.replace(budget_s=budget), {"mAP50_segm": value})
        metrics_file(tmp_path, m.replace(shuffle=False, variant="one_epoch"), {"mAP50_segm": 30.0})
    results = build_results(_runs(tmp_path), 2, "")
    cells = results.cells["d"]
    # No one-epoch run: no `full@one_epoch` cell (the 3-epoch run is not one), so claim 6 is not run.
    assert set(cells) == {"full", "full@no_shuffle"}
    assert cells["full"].stat("mAP50_segm").mean == 90.0 and cells["full"].stand_in == ""
    assert cells["full@no_shuffle"].stat("mAP50_segm").mean == 30.0
    curve = results.curves["d"]["full"]
    assert [p.config["budget_s"] for p in curve] == [10.0, 60.0]
    # No timing rows: no time (the budget is not the time), and the point says so.
    assert curve[0].stat("after_acquisition_s").mean is None and "no timing rows" in curve[0].note


def test_only_budget_runs_fill_the_benchmark_row_as_a_stand_in(tmp_path):
    meta = RunMeta(run="t", dataset="d", method="full", seed=1, shuffle=True, trial=0)
    for budget, value in ((10.0, 20.0), (60.0, 70.0)):
        metrics_file(tmp_path, meta.replace(budget_s=budget), {"mAP50_segm": value})
    full = build_results(_runs(tmp_path), 1, "").cells["d"]["full"]
    assert full.config["budget_s"] == 60.0 and "the largest budget (60 s) stands in" in full.stand_in


def test_a_budget_point_with_timing_rows_has_its_median_time(tmp_path):
    from fastsegm.reporting.cells import time_of

    meta = RunMeta(run="t", dataset="d", method="full", seed=1, shuffle=True, budget_s=10.0)
    rows = []
    for trial, seconds in enumerate((10.5, 11.0, 30.0)):  # one slow trial
        metrics_file(tmp_path, meta.replace(trial=trial), {"mAP50_segm": 20.0})
        rows.append(timing_row(meta.replace(trial=trial), "finetune", seconds))
    write_timing_csv(tmp_path / "t.csv", rows)
    (point,) = build_results(_runs(tmp_path), 3, "").curves["d"]["full"]
    assert point.stat("after_acquisition_s").mean == pytest.approx(17.1667, abs=1e-3)
    assert time_of(point) == 11.0 and point.note == ""


def test_a_no_shuffle_run_and_its_one_epoch_snapshot_share_a_cell(tmp_path):
    meta = RunMeta(run="t", dataset="d", method="full", seed=1, trial=0)
    metrics_file(tmp_path, meta.replace(variant="no_shuffle", shuffle=False), {"mAP50_segm": 30.0})
    metrics_file(tmp_path, meta.replace(variant="one_epoch", shuffle=False), {"mAP50_segm": 29.0})
    metrics_file(tmp_path, meta.replace(variant="one_epoch", shuffle=True), {"mAP50_segm": 80.0})
    cells = build_results(_runs(tmp_path), 1, "").cells["d"]
    assert set(cells) == {"full@no_shuffle", "full@one_epoch"}
    assert cells["full@no_shuffle"].stat("mAP50_segm").mean == 30.0 and cells["full@no_shuffle"].note == ""
    assert cells["full@one_epoch"].stat("mAP50_segm").mean == 80.0
