"""Finding and loading tidy files; every bad input gives an error naming the file and field."""

import json

import pytest

from fastsegm.provenance import RunMeta
from fastsegm.reporting.collect import collect, load_metrics_file
from fastsegm.timing import TIMING_COLUMNS, timing_row, write_timing_csv
from reporting_fakes import metrics_file

META = RunMeta(run="t", dataset="synth_ycbv", method="ours", trial=0, seed=1, n_B=4, shuffle=True)


def test_collect_finds_metrics_timings_and_provenance_and_skips_the_rest(tmp_path):
    metrics_file(tmp_path, META, {"mAP50_segm": 50.0})
    write_timing_csv(tmp_path / "a" / "timing.csv", [timing_row(META, "rpn", 1.5, 10, "cpu")])
    (tmp_path / "provenance.json").write_text(json.dumps({"config": {"trials": 3}, "git_revision": "abc",
                                                          "versions": {}}))
    (tmp_path / "pred.json").write_text(json.dumps([{"image_id": 1, "score": 0.5}]))
    (tmp_path / "gt.json").write_text(json.dumps({"images": [], "annotations": []}))
    (tmp_path / "splits.csv").write_text("a,b\n1,2\n")
    (tmp_path / "other.json").write_text(json.dumps({"meta": {"run": "t"}, "loss": 1}))
    got = collect(tmp_path)
    assert len(got.metrics) == 1 and got.metrics[0]["mAP50_bbox"] == 50.0
    assert got.metrics[0]["meta"]["n_B"] == 4 and got.metrics[0]["meta"]["shuffle"] is True
    assert len(got.timings) == 1
    row = got.timings[0]
    assert row["seconds"] == 1.5 and row["n_B"] == 4 and row["shuffle"] is True and row["variant"] is None
    assert row["n_images"] == 10 and row["trial"] == 0
    assert len(got.provenance) == 1 and got.provenance[0]["git_revision"] == "abc"


def test_run_filter_keeps_only_that_run_and_names_the_runs_seen(tmp_path):
    metrics_file(tmp_path, META, {"mAP50_segm": 50.0})
    metrics_file(tmp_path, META.replace(run="other"), {"mAP50_segm": 40.0}, name="o.json")
    (tmp_path / "provenance.json").write_text(json.dumps({"config": {"run": "other"}, "git_revision": "x",
                                                          "versions": {}}))
    got = collect(tmp_path, run="t")
    assert len(got.metrics) == 1 and got.provenance == []
    assert len(collect(tmp_path, run="other").provenance) == 1
    with pytest.raises(FileNotFoundError, match=r"no metrics file of run 'nope'.*'other', 't'"):
        collect(tmp_path, run="nope")


def test_missing_folder_and_empty_folder(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        collect(tmp_path / "absent")
    with pytest.raises(FileNotFoundError, match="no metrics JSON"):
        collect(tmp_path)


def _write(tmp_path, data):
    path = tmp_path / "m.json"
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


GOOD = {"mAP50_bbox": 1.0, "mAP50_segm": 2.0, "mAP70_bbox": 3.0, "mAP70_segm": 4.0, "meta": META.to_dict()}


@pytest.mark.parametrize("change, message", [
    ({"mAP70_bbox": None}, "mAP70_bbox = None: expected a finite number"),
    ({"mAP50_segm": 120.0}, r"mAP50_segm = 120.0: expected a percentage in \[0, 100\]"),
    ({"mAP50_bbox": "high"}, "mAP50_bbox = 'high'"),
    ({"meta": {**META.to_dict(), "colour": "red"}}, "unknown meta fields"),
    ({"meta": {**META.to_dict(), "n_B": 2.5}}, r"meta.n_B = 2.5: expected an integer"),
    ({"meta": {**META.to_dict(), "shuffle": "maybe"}}, "meta.shuffle = 'maybe'"),
    ({"meta": {**META.to_dict(), "method": None}}, "meta.method is missing"),
    ({"meta": {**META.to_dict(), "dataset": 3}}, "meta.dataset = 3: expected a string"),
])
def test_bad_metrics_file_is_named(tmp_path, change, message):
    path = _write(tmp_path, {**GOOD, **change})
    with pytest.raises(ValueError, match=message) as info:
        collect(tmp_path)
    assert str(path) in str(info.value)


def test_metrics_file_lacking_a_metric(tmp_path):
    data = dict(GOOD)
    del data["mAP70_segm"]
    path = _write(tmp_path, data)
    with pytest.raises(ValueError, match="lacks 'mAP70_segm'"):
        load_metrics_file(path)


def test_invalid_json_is_named(tmp_path):
    path = _write(tmp_path, '{"mAP50_segm": 3, "meta": {')
    with pytest.raises(ValueError, match="not valid JSON") as info:
        collect(tmp_path)
    assert str(path) in str(info.value)


def test_timing_csv_with_a_wrong_header(tmp_path):
    metrics_file(tmp_path, META, {"mAP50_segm": 50.0})
    (tmp_path / "t.csv").write_text("run,phase,seconds\nt,rpn,1\n")
    with pytest.raises(ValueError, match="timing CSV header"):
        collect(tmp_path)


@pytest.mark.parametrize("column, value, message", [
    ("seconds", "fast", "seconds = 'fast': expected a number"),
    ("seconds", "-2", "expected a number >= 0"),
    ("trial", "x", "meta.trial = 'x': expected an integer"),
    ("phase", "", "empty phase name"),
    ("phase", "evaluation", "phase 'evaluation' is not a timed phase; PHASES"),
    ("cpu_seconds", "lots", "cpu_seconds = 'lots': expected a number"),
    ("cpu_seconds", "-1", "cpu_seconds = '-1': expected a number >= 0 or empty"),
    ("threads", "1.5", "threads = '1.5': expected an integer"),
    ("threads", "0", "threads = '0': expected an integer >= 1 or empty"),
])
def test_bad_timing_cell_names_file_and_line(tmp_path, column, value, message):
    metrics_file(tmp_path, META, {"mAP50_segm": 50.0})
    row = {k: ("" if v is None else v) for k, v in timing_row(META, "rpn", 1.0).items()}
    row[column] = value
    path = tmp_path / "t.csv"
    path.write_text(",".join(TIMING_COLUMNS) + "\n" + ",".join(str(row[k]) for k in TIMING_COLUMNS) + "\n")
    with pytest.raises(ValueError, match=message) as info:
        collect(tmp_path)
    assert f"{path}:2" in str(info.value)


@pytest.mark.parametrize("dropped", [("cpu_seconds", "threads"), ("head", "cpu_seconds", "threads")])
def test_older_timing_csvs_are_read_without_conditions(tmp_path, dropped):
    """Files written before `cpu_seconds` / `threads` (and `head`) existed: those cells are null."""
    metrics_file(tmp_path, META, {"mAP50_segm": 50.0})
    columns = [c for c in TIMING_COLUMNS if c not in dropped]
    row = {k: ("" if v is None else v) for k, v in timing_row(META, "rpn", 1.5, device="cpu").items()}
    (tmp_path / "t.csv").write_text(",".join(columns) + "\n" + ",".join(str(row[k]) for k in columns) + "\n")
    (timing,) = collect(tmp_path).timings
    assert timing["seconds"] == 1.5 and timing["cpu_seconds"] is None and timing["threads"] is None
    assert timing["device"] == "cpu"


def test_timing_rows_carry_cpu_time_and_threads(tmp_path):
    metrics_file(tmp_path, META, {"mAP50_segm": 50.0})
    write_timing_csv(tmp_path / "t.csv", [timing_row(META, "stage2", 2.0, cpu_seconds=1.5, threads=2)])
    (timing,) = collect(tmp_path).timings
    assert (timing["phase"], timing["cpu_seconds"], timing["threads"]) == ("stage2", 1.5, 2)


def test_a_phase_outside_the_list_cannot_be_written():
    with pytest.raises(ValueError, match="phase 'warmup' is not a timed phase"):
        timing_row(META, "warmup", 1.0)
