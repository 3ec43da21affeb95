"""Timings that show their conditions (issue 14) and Train Time that counts every phase (issue 10).

Each timing row records the phase's CPU time and threads; the report flags a phase that had a CPU
for under half its wall time, and leaves rows without those cells (older files) unchecked.
"""

import pytest

from fastsegm.provenance import RunMeta
from fastsegm.reporting.collect import collect
from fastsegm.reporting.methods import load_methods
from fastsegm.reporting.runs import join_runs
from fastsegm.reporting.timings import after_acquisition_table, phase_table
from fastsegm.timing import (LOADED_CPU_FRACTION, PHASES, PhaseTimer, TIMING_COLUMNS, is_loaded, timing_row,
                             untimed, utilisation, write_timing_csv)
from reporting_fakes import PAPER_METHODS, metrics_file

META = RunMeta(run="t", dataset="synth_ycbv", method="ours", head="falkon", seed=0, shuffle=True, n_B=2)


def _runs(tmp_path):
    got = collect(tmp_path)
    return join_runs(got.metrics, got.timings)


def _methods(tmp_path):
    import yaml

    path = tmp_path / "methods.yaml"
    path.write_text(yaml.safe_dump({"methods": PAPER_METHODS}))
    return load_methods(path)


def test_the_flag_is_cpu_under_half_the_wall_time():
    assert LOADED_CPU_FRACTION == 0.5
    assert utilisation(10.0, 15.0, 2) == pytest.approx(0.75)
    assert is_loaded(10.0, 9.0, 2) is False       # serial work at 2 threads: CPU / wall 0.9, not loaded
    assert is_loaded(10.0, 4.0, 1) is True        # half the time without a CPU
    assert is_loaded(10.0, 4.0, 2) is True        # CPU / (wall x threads) = 0.2 < 0.5 / 2
    assert is_loaded(10.0, None, 1) is None and is_loaded(10.0, 4.0, None) is None   # not recorded
    assert is_loaded(0.0, 0.0, 1) is None
    assert is_loaded(10.0, 1.0, 1, device="cuda:NVIDIA H100") is None               # the CPU waits for the GPU


def test_cache_read_and_stage2_count_in_train_time_and_after_acquisition(tmp_path):
    metrics_file(tmp_path, META.replace(trial=0), {"mAP50_segm": 40.0})
    write_timing_csv(tmp_path / "t.csv", [timing_row(META.replace(trial=0, n_B=None), "extraction", 10.0, 4),
                                          timing_row(META.replace(trial=0), "cache_read", 0.5),
                                          timing_row(META.replace(trial=0), "stage2", 0.25),
                                          timing_row(META.replace(trial=0), "rpn", 1.0)])
    (run,) = _runs(tmp_path)
    assert run.train_time_s == pytest.approx(11.75) and run.after_acquisition_s == pytest.approx(1.75)


def test_a_loaded_phase_is_flagged_in_both_tables(tmp_path):
    for trial, rpn_cpu in ((0, 1.9), (1, 0.3)):  # trial 1's rpn had a CPU 30 % of the time
        meta = META.replace(trial=trial, seed=trial)
        metrics_file(tmp_path, meta, {"mAP50_segm": 40.0})
        write_timing_csv(tmp_path / f"t{trial}.csv", [
            timing_row(meta, "stage2", 1.0, device="cpu", cpu_seconds=0.95, threads=1),
            timing_row(meta, "rpn", 1.0, device="cpu", cpu_seconds=rpn_cpu, threads=2)])
    runs = _runs(tmp_path)
    methods = _methods(tmp_path)
    phases = {r["phase"]: r for r in phase_table(runs, 2, methods).records}
    assert phases["rpn"]["loaded_trials"] == 1 and phases["rpn"]["checked_trials"] == 2
    assert phases["rpn"]["utilisation_mean"] == pytest.approx((0.95 + 0.15) / 2)
    assert phases["rpn"]["threads"] == "2" and phases["stage2"]["loaded_trials"] == 0
    table = phase_table(runs, 2, methods)
    rows = {row[3]: row for row in table.rows}
    assert rows["rpn"][-1] == "**loaded** (1 of 2 trials)" and rows["stage2"][-1] == "no"
    assert any("Loaded:" in note for note in table.notes)
    (after,) = after_acquisition_table(runs, 2, methods).records
    assert after["loaded_phases"] == "rpn (1 of 2)"


def test_old_timing_csvs_are_read_and_never_flagged(tmp_path):
    """A file from before cpu_seconds / threads: read, its phases unchecked ("—"), not flagged."""
    old_columns = [c for c in TIMING_COLUMNS if c not in ("cpu_seconds", "threads")]
    meta = META.replace(trial=0)
    metrics_file(tmp_path, meta, {"mAP50_segm": 40.0})
    row = {k: ("" if v is None else v) for k, v in timing_row(meta, "rpn", 2.0, device="cpu").items()}
    (tmp_path / "t.csv").write_text(",".join(old_columns) + "\n" + ",".join(str(row[c]) for c in old_columns) + "\n")
    (run,) = _runs(tmp_path)
    assert run.train_time_s == 2.0 and run.loaded("rpn") is None and run.loaded_phases == ()
    methods = _methods(tmp_path)
    (record,) = phase_table([run], 1, methods).records
    assert record["checked_trials"] == 0 and record["utilisation_n"] == 0
    assert phase_table([run], 1, methods).rows[0][-1] == "—"
    assert after_acquisition_table([run], 1, methods).records[0]["loaded_phases"] == "—"


def test_a_phase_timer_records_cpu_time_and_threads_and_refuses_nesting():
    import torch

    timer = PhaseTimer()
    with timer.phase("stage2"):
        sum(range(200_000))
    assert timer.cpu_seconds["stage2"] > 0 and timer.threads["stage2"] == torch.get_num_threads()
    with pytest.raises(RuntimeError, match="phases do not nest"):
        with timer.phase("rpn"):
            with timer.phase("detection"):
                pass
    with pytest.raises(RuntimeError, match="phases do not nest"):
        with untimed("bookkeeping"):
            with timer.phase("detection"):
                pass
    with pytest.raises(ValueError, match="not a timed phase"):
        with timer.phase("evaluation"):
            pass
    timer.add("rpn", 1.0, cpu_seconds=None)  # measured elsewhere without CPU time: unknown from then on
    assert timer.cpu_seconds["rpn"] is None and set(timer.seconds) <= set(PHASES)
