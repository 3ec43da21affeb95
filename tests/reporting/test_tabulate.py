"""`fastsegm tabulate`: metrics JSON + timing CSVs -> results.csv, per_class.csv, timings.csv; the
readers the report uses; every bad input named; torch-free."""

import csv
import json
import re

import pytest

from fastsegm.cli import main
from fastsegm.provenance import RunMeta
from fastsegm.reporting.tidy import (PER_CLASS_COLUMNS, RESULT_COLUMNS, read_results_csv, read_timings_csv,
                                     tabulate)
from fastsegm.evaluation.prediction_speed import speed_record, write_speed
from fastsegm.timing import TIMING_COLUMNS, timing_row, write_timing_csv
from reporting_fakes import metrics_file, write_methods

META = RunMeta(run="tiny", dataset="synth_ycbv", method="ours", head="falkon", variant=None, trial=0, seed=3,
               shuffle=True)


@pytest.fixture
def folder(tmp_path):
    """One training folder: two models of an n_B sweep (one scored with the COCO cross-check), timings
    with one extraction shared by the sweep."""
    root = tmp_path / "trial0"
    for n_B, segm in ((2, 40.0), (5, 50.0)):
        path = metrics_file(root, META.replace(n_B=n_B), {"mAP50_segm": segm}, name=f"model_nB{n_B}.json")
        data = json.loads(path.read_text())
        data.update(per_class={"mug": {"category_id": 1, "num_gt": 4, "num_detections": 6, "AP50_bbox": 50.0,
                                       "AP50_segm": segm, "AP70_bbox": 10.0, "AP70_segm": None},
                               "drill": {"category_id": 3, "num_gt": 2, "num_detections": 0, "AP50_bbox": 0.0,
                                         "AP50_segm": 0.0, "AP70_bbox": 0.0, "AP70_segm": 0.0}},
                    coco={"AP50_bbox": 41.0, "AP50_segm": 42.0, "AP70_bbox": 43.0, "AP70_segm": 44.0} if n_B == 2
                    else None, num_images=5, num_gt=6, num_detections=6, box_convention="continuous",
                    ap_convention="devkit",
                    bootstrap={"resamples": 1000, "seed": 0, "level": 0.95,
                               "intervals": {"mAP50_bbox": [30.0, 60.0], "mAP50_segm": [35.5, 44.5],
                                             "mAP70_bbox": [20.0, 30.0], "mAP70_segm": None}}
                    if n_B == 2 else None)
        path.write_text(json.dumps(data))
    # nB5 was predicted by `fastsegm predict --models` (a speed file); nB2 elsewhere (none).
    write_speed(root / "predictions" / "model_nB5.json",
                speed_record(5, 0.8, 0.3, meta=META.replace(n_B=5).to_dict(), model="model_nB5"))
    rows = [timing_row(META, "extraction", 10.0, 5, "cpu")]
    rows += [timing_row(META.replace(n_B=n_B), "rpn", float(n_B), None, "cpu") for n_B in (2, 5)]
    write_timing_csv(root / "timing.csv", rows)
    return root


def _args(folder, out):
    return ["-q", "tabulate", "--metrics", *map(str, sorted((folder / "metrics").glob("*.json"))),
            "--timings", str(folder / "timing.csv"), "--results-csv", str(out / "results.csv"),
            "--timings-csv", str(out / "timings.csv"),
            "--speeds", *map(str, sorted((folder / "predictions").glob("*.speed.json")))]


def test_a_speed_file_of_no_tabulated_model_is_named(folder, tmp_path, capsys):
    write_speed(folder / "predictions" / "model_nB9.json",
                speed_record(5, 1.0, meta=META.replace(n_B=9).to_dict(), model="model_nB9"))
    assert main(_args(folder, tmp_path / "out")) == 2
    err = capsys.readouterr().err
    assert "model_nB9.speed.json: 0 metrics files of the same meta and model (model_nB9)" in err
    assert not (tmp_path / "out").exists()   # checked before anything is written


def _stream_file(folder, n_B, model, **changes):
    data = {"rate_fps": 10.0, "frames": 5, "extraction_fps": 19.5, "fell_behind": False, "keeps_up": True,
            "last_frame_to_model_s": 2.25,
            "meta": META.replace(n_B=n_B).to_dict(), "model": model, **changes}
    path = folder / "models" / f"stream_{model}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))
    return path


def test_a_stream_file_joins_its_model_and_a_bad_one_is_named(folder, tmp_path, capsys):
    stream = _stream_file(folder, 2, "model_nB2")
    out = tmp_path / "out"
    assert main(_args(folder, out) + ["--streams", str(stream)]) == 0
    _, rows = _csv(out / "results.csv")
    first, second = rows
    assert (first["stream_rate_fps"], first["stream_extraction_fps"], first["stream_kept_up"],
            first["last_frame_to_model_s"]) == ("10.0", "19.5", "1.0", "2.25")
    assert second["last_frame_to_model_s"] == "" and second["stream_kept_up"] == ""
    record = read_results_csv(out / "results.csv")[0]
    assert record["last_frame_to_model_s"] == 2.25 and record["stream_kept_up"] == 1.0
    # One that fell behind, at the read speed (no rate): 0 and an empty rate.
    _stream_file(folder, 2, "model_nB2", rate_fps=None, keeps_up=False)
    assert main(_args(folder, out) + ["--streams", str(stream)]) == 0
    first = _csv(out / "results.csv")[1][0]
    assert first["stream_rate_fps"] == "" and first["stream_kept_up"] == "0.0"
    capsys.readouterr()
    orphan = _stream_file(folder, 9, "model_nB9")
    assert main(_args(folder, tmp_path / "bad") + ["--streams", str(orphan)]) == 2
    assert f"{orphan}: 0 metrics files of the same meta and model (model_nB9)" in capsys.readouterr().err
    not_stream = folder / "models" / "other.json"
    not_stream.write_text(json.dumps({"fps": 3}))
    assert main(_args(folder, tmp_path / "bad") + ["--streams", str(not_stream)]) == 2
    assert f"{not_stream}: not a stream file" in capsys.readouterr().err
    assert main(_args(folder, tmp_path / "bad") + ["--streams", str(stream), str(stream)]) == 2
    assert "a second stream file for" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()


def _csv(path):
    with open(path, newline="") as handle:
        reader = csv.DictReader(handle)
        return reader.fieldnames, list(reader)


def test_tables_hold_every_model_class_and_timing_row(folder, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(_args(folder, out)) == 0
    assert "2 rows" in capsys.readouterr().out
    header, rows = _csv(out / "results.csv")
    assert tuple(header) == RESULT_COLUMNS
    assert header[:11] == ["run", "dataset", "method", "head", "variant", "trial", "seed", "n_B", "budget_s",
                           "shuffle", "model"]
    first, second = rows
    assert (first["model"], first["n_B"], first["head"], first["variant"]) == ("model_nB2", "2", "falkon", "")
    assert float(first["mAP50_segm"]) == 40.0 and float(second["mAP50_segm"]) == 50.0
    assert float(first["coco_AP70_segm"]) == 44.0 and second["coco_AP50_bbox"] == ""   # scored with --no-coco
    # The one join rule: the shared extraction counts in both models' train time, not after acquisition.
    assert float(first["train_time_s"]) == 12.0 and float(first["after_acquisition_s"]) == 2.0
    assert float(second["train_time_s"]) == 15.0
    assert first["num_images"] == "5" and first["metrics_file"].endswith("model_nB2.json")
    assert first["predict_fps"] == "" and second["predict_fps"] == "6.25"   # no speed file for nB2
    # How each file was scored, and the bootstrap intervals (empty where scored with --bootstrap 0).
    assert (first["ap_convention"], first["box_convention"], first["ci_resamples"], first["ci_seed"],
            first["ci_level"], first["ci_unit"]) == ("devkit", "continuous", "1000", "0", "0.95", "image")
    assert (first["mAP50_segm_ci_low"], first["mAP50_segm_ci_high"]) == ("35.5", "44.5")
    assert first["mAP70_segm_ci_low"] == "" and second["mAP50_segm_ci_low"] == "" and second["ci_resamples"] == ""
    header, per_class = _csv(out / "per_class.csv")
    assert tuple(header) == PER_CLASS_COLUMNS and len(per_class) == 4
    mug = next(r for r in per_class if r["model"] == "model_nB5" and r["class"] == "mug")
    assert mug["AP50_segm"] == "50.0" and mug["AP70_segm"] == "" and mug["num_gt"] == "4"
    header, timings = _csv(out / "timings.csv")
    assert tuple(header) == TIMING_COLUMNS and len(timings) == 3
    assert not [p for p in out.iterdir() if p.name.startswith(".")]   # atomic: no temporary left
    # The readers give the report what the files hold, typed.
    (record, _) = read_results_csv(out / "results.csv")
    assert record["meta"] == META.replace(n_B=2).to_dict() and record["mAP50_segm"] == 40.0
    assert record["path"].endswith("results.csv:2 (model_nB2)")
    assert (record["mAP50_segm_ci_low"], record["mAP50_segm_ci_high"], record["coco_AP70_segm"]) == (35.5, 44.5, 44.0)
    assert record["evaluation"] == {"ap_convention": "devkit", "box_convention": "continuous", "ci_resamples": 1000,
                                    "ci_seed": 0, "ci_level": 0.95, "ci_unit": "image"}
    assert read_results_csv(out / "results.csv")[1]["mAP50_segm_ci_low"] is None
    assert record["predict_fps"] is None and read_results_csv(out / "results.csv")[1]["predict_fps"] == 6.25
    typed = read_timings_csv(out / "timings.csv")
    assert typed[0]["seconds"] == 10.0 and typed[0]["n_B"] is None and typed[0]["shuffle"] is True


def test_per_class_csv_path_can_be_named(folder, tmp_path):
    out = tmp_path / "o"
    assert main(_args(folder, out) + ["--per-class-csv", str(out / "pc" / "classes.csv")]) == 0
    assert (out / "pc" / "classes.csv").exists() and not (out / "per_class.csv").exists()


def _break(folder, how):
    metrics = folder / "metrics" / "model_nB2.json"
    if how == "missing metrics":
        metrics.unlink()
        return str(metrics), "metrics file is missing"
    if how == "not metrics":
        metrics.write_text(json.dumps({"images": []}))
        return str(metrics), "not a metrics file"
    if how == "bad mAP":
        data = json.loads(metrics.read_text())
        data["mAP70_bbox"] = 140.0
        metrics.write_text(json.dumps(data))
        return str(metrics), r"mAP70_bbox = 140.0: expected a percentage"
    if how == "bad per-class AP":
        data = json.loads(metrics.read_text())
        data["per_class"]["mug"]["AP50_bbox"] = "high"
        metrics.write_text(json.dumps(data))
        return str(metrics), "per_class.mug.AP50_bbox = 'high'"
    if how in ("bad interval", "bad bootstrap", "bad convention", "lone bound", "bad level", "bad unit"):
        data = json.loads(metrics.read_text())
        where = {"bad interval": ("bootstrap.intervals.mAP50_segm", "has its low bound above its high bound"),
                 "bad bootstrap": ("bootstrap", "expected an object with 'intervals' or null"),
                 "bad convention": ("ap_convention = 'rational'", r"expected one of \['devkit', 'exact', 'authors'\]"),
                 "lone bound": ("bootstrap.intervals.mAP50_bbox", r"expected \[low, high\] \(percent\) or null"),
                 "bad level": ("bootstrap.level = 95", "expected a coverage between 0 and 1"),
                 "bad unit": ("bootstrap.unit = 'scene'", r"expected one of \['image', 'sequence'\]")}[how]
        if how == "bad interval":
            data["bootstrap"]["intervals"]["mAP50_segm"] = [50.0, 40.0]
        elif how == "bad bootstrap":
            data["bootstrap"] = [1, 2]
        elif how == "bad convention":
            data["ap_convention"] = "rational"
        elif how == "lone bound":
            data["bootstrap"]["intervals"]["mAP50_bbox"] = [30.0]
        elif how == "bad unit":
            data["bootstrap"]["unit"] = "scene"
        else:
            data["bootstrap"]["level"] = 95
        metrics.write_text(json.dumps(data))
        return f"{metrics}: {where[0]}", where[1]
    if how == "missing timing":
        (folder / "timing.csv").unlink()
        return str(folder / "timing.csv"), "does not exist"
    if how == "not timing":
        (folder / "timing.csv").write_text("a,b\n1,2\n")
        return str(folder / "timing.csv"), "not a timing CSV"
    if how == "repeated timing":
        write_timing_csv(folder / "timing.csv", [timing_row(META, "extraction", 1.0)] * 2)
        return str(folder / "timing.csv") + ":3", "repeats phase 'extraction'"
    if how == "same meta":
        other = folder / "metrics" / "model_nB5.json"
        data = json.loads(other.read_text())
        data["meta"]["n_B"] = 2
        other.write_text(json.dumps(data))
        return str(other), "have the same meta"
    raise AssertionError(how)


@pytest.mark.parametrize("how", ["missing metrics", "not metrics", "bad mAP", "bad per-class AP", "bad interval",
                                 "bad bootstrap", "bad convention", "lone bound", "bad level", "bad unit", "missing timing",
                                 "not timing", "repeated timing", "same meta"])
def test_bad_input_is_named_and_nothing_is_written(folder, tmp_path, capsys, how):
    out = tmp_path / "out"
    args = _args(folder, out)
    named, message = _break(folder, how)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("fastsegm tabulate: error: ") and named in err
    assert re.search(message, err), err
    assert not out.exists()


def test_results_table_reader_names_bad_rows(folder, tmp_path):
    out = tmp_path / "out"
    assert main(_args(folder, out)) == 0
    path = out / "results.csv"
    header, rows = _csv(path)
    text = path.read_text()
    # A table written before `head` existed still reads (head null).
    legacy = tmp_path / "legacy.csv"
    with open(legacy, "w", newline="") as handle:
        writer = csv.DictWriter(handle, [h for h in header if h != "head"], extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    assert read_results_csv(legacy)[0]["meta"]["head"] is None
    # ... and one written before the intervals and conventions existed reads them as null.
    older = tmp_path / "older.csv"
    with open(older, "w", newline="") as handle:
        kept = [h for h in header if "_ci_" not in h and h not in ("ap_convention", "ci_resamples", "ci_seed",
                                                                   "ci_level", "ci_unit", "box_convention")]
        writer = csv.DictWriter(handle, kept, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    old = read_results_csv(older)[0]
    assert old["mAP50_segm_ci_low"] is None and old["evaluation"]["ap_convention"] is None
    assert old["coco_AP50_bbox"] == 41.0
    for cell, message in (("35.5", "bad.csv:2: mAP50_segm_ci_low = 'wide'"),
                          ("", r"bad.csv:2: mAP50_segm_ci_low/high: an interval needs both bounds")):
        broken = [dict(rows[0], mAP50_segm_ci_low="wide" if cell else "")] + rows[1:]
        with open(tmp_path / "bad.csv", "w", newline="") as handle:
            writer = csv.DictWriter(handle, header)
            writer.writeheader()
            writer.writerows(broken)
        with pytest.raises(ValueError, match=message):
            read_results_csv(tmp_path / "bad.csv")
    broken = [dict(rows[0], predict_fps="-3")] + rows[1:]
    with open(tmp_path / "bad.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, header)
        writer.writeheader()
        writer.writerows(broken)
    with pytest.raises(ValueError, match=r"bad.csv:2: predict_fps = '-3': expected a finite number >= 0"):
        read_results_csv(tmp_path / "bad.csv")
    (tmp_path / "bad.csv").write_text(text.replace(",40.0,", ",forty,", 1))
    with pytest.raises(ValueError, match=r"bad.csv:2: mAP50_bbox = 'forty'"):
        read_results_csv(tmp_path / "bad.csv")
    (tmp_path / "cols.csv").write_text("run,dataset\nx,y\n")
    with pytest.raises(ValueError, match=r"cols.csv: not a results table; missing column\(s\) \['method'"):
        read_results_csv(tmp_path / "cols.csv")
    (tmp_path / "empty.csv").write_text(text.splitlines()[0] + "\n")
    with pytest.raises(ValueError, match="empty.csv: the results table has no row"):
        read_results_csv(tmp_path / "empty.csv")
    with pytest.raises(FileNotFoundError, match="absent.csv does not exist"):
        read_results_csv(tmp_path / "absent.csv")


def test_tabulate_and_report_do_not_import_torch(folder, tmp_path):
    """The DAG's tabulate and report jobs are torch-free: a fresh interpreter never loads it."""
    import subprocess
    import sys

    out = tmp_path / "out"
    methods = write_methods(tmp_path / "methods.yaml")
    report = ["-q", "report", "--results-csv", str(out / "results.csv"), "--timings-csv", str(out / "timings.csv"),
              "--methods", str(methods), "--out", str(tmp_path / "report")]
    code = ("import json, sys; from fastsegm.cli import main; "
            "rcs = [main(a) for a in json.loads(sys.argv[1])]; "
            "assert 'torch' not in sys.modules, 'torch was imported'; sys.exit(max(rcs))")
    done = subprocess.run([sys.executable, "-c", code, json.dumps([_args(folder, out), report])],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "report" / "report.md").exists()


def test_a_speed_file_given_twice_is_named(folder, tmp_path, capsys):
    speed = str(folder / "predictions" / "model_nB5.speed.json")
    assert main([*_args(folder, tmp_path / "out"), speed]) == 2
    assert "model_nB5.speed.json: a second speed file for" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
