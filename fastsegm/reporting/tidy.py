"""The tidy tables of a run: metrics files + timing CSVs -> results.csv, per_class.csv, timings.csv.

`tabulate` is the one place where the per-folder files meet (`fastsegm tabulate`); the report
reads only its tables (`load_tables`). Torch-free.

results.csv: one row per metrics file: the RunMeta fields, `model` (the metrics file's stem, which
is the model's name), the four VOC07 mAPs, their bootstrap intervals (`mAP50_bbox_ci_low`,
`mAP50_bbox_ci_high`, ...), the pycocotools cross-check (`coco_AP50_bbox`, ...), counts, how the
file was scored (`box_convention`, `ap_convention`, `ci_resamples`, `ci_seed`, `ci_level`,
`ci_unit`), and `train_time_s` / `after_acquisition_s` from the join rule of
`fastsegm.reporting.runs`, for readers of the table; the report recomputes them from timings.csv
with the same function. Optional values
are empty where the file has none (scored with --no-coco or --bootstrap 0, or written before they
existed): the columns are always there, so the table's schema does not depend on how it was
scored. The columns are listed in docs/workflow.md.
per_class.csv: long, one row per (metrics file, class): the same key columns, then class,
category_id, num_gt, num_detections, the class's four APs and the 11 points of each AP's precision /
recall curve (`AP50_bbox_pr0` ... `AP50_bbox_pr10`: `fastsegm.reporting.per_class`). Long rather
than a JSON column of results.csv, because the classes differ between datasets and a long table
filters and plots as is.
timings.csv: every timing row, typed and checked (TIMING_COLUMNS), concatenated.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from fastsegm.atomic import write_text
from fastsegm.evaluation.prediction_speed import identity, read_speed
from fastsegm.provenance import RunMeta
from fastsegm.reporting.collect import (METRIC_KEYS, Collected, checked_percent, load_metrics_file,
                                        load_timing_file, select_run, typed_meta)
from fastsegm.reporting.per_class import PER_CLASS_COLUMNS, read_per_class_csv, rows_of_metrics
from fastsegm.reporting.runs import check_unique_timing_rows, join_runs
from fastsegm.reporting.scoring import (CI_KEYS, COCO_KEYS, EVALUATION_FIELDS, EXTRA_KEYS, SPEED_KEYS,
                                        STREAM_KEYS, from_results_row)
from fastsegm.stream.run import read_stream_report
from fastsegm.timing import write_timing_csv

COCO_COLUMNS = COCO_KEYS
COUNT_COLUMNS = ("num_images", "num_gt", "num_detections")
RESULT_COLUMNS = (RunMeta.FIELDS + ("model",) + METRIC_KEYS + CI_KEYS + COCO_COLUMNS + COUNT_COLUMNS
                  + EVALUATION_FIELDS + ("train_time_s", "after_acquisition_s") + SPEED_KEYS + STREAM_KEYS
                  + ("metrics_file",))
#: Columns results.csv may lack: added to RunMeta after the first tables (read as null).
OPTIONAL_COLUMNS = ("head",)


def _csv_text(columns: Sequence[str], rows: Iterable[dict[str, Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(columns), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if row.get(k) is None else row[k]) for k in columns})
    return buffer.getvalue()


def _read_metrics(path: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """(typed record, raw JSON) of one metrics file; ValueError naming it when it is not one."""
    from fastsegm.data.json_files import read_json

    data = read_json(path, "metrics file")
    record = load_metrics_file(path, data)
    if record is None:
        raise ValueError(f"{path}: not a metrics file (a JSON object with 'meta' and 'mAP50_segm', "
                         "as `fastsegm evaluate` writes)")
    return record, data


def tabulate(metrics_files: Sequence[str | os.PathLike], timing_files: Sequence[str | os.PathLike],
             results_csv: str | os.PathLike, timings_csv: str | os.PathLike,
             per_class_csv: str | os.PathLike | None = None,
             speed_files: Sequence[str | os.PathLike] = (),
             stream_files: Sequence[str | os.PathLike] = ()) -> dict[str, int]:
    """Write results.csv, per_class.csv (default: beside results.csv) and timings.csv, atomically.

    Every input is read and checked before anything is written, and the metrics are joined with the
    timings once (so an ambiguous timing row fails here, not in the report). speed_files: the
    prediction speed files (`fastsegm.evaluation.prediction_speed`), each joined to the metrics
    file of the same meta and model (`predict_fps`; empty for a model without one). stream_files:
    the stream.json of stream runs (`fastsegm stream`), joined the same way (STREAM_KEYS). Returns the
    row counts. Raises FileNotFoundError for a missing input, ValueError naming the file (and
    line) for a file that is not a metrics file / timing CSV / speed file, a bad value, two
    metrics files of one run, a timing phase given twice, or a speed file that no metrics file
    (or more than one) matches.
    """
    if not metrics_files:
        raise ValueError("no metrics file given; nothing to tabulate")
    records, per_class = [], []
    for name in metrics_files:
        path = Path(name)
        record, data = _read_metrics(path)
        keys = {**record["meta"], "model": path.stem}
        extra = {**{k: record.get(k) for k in EXTRA_KEYS}, **record["evaluation"], "metrics_file": str(path),
                 **{k: data.get(k) for k in COUNT_COLUMNS}}
        records.append((record, keys, extra))
        per_class += rows_of_metrics(data, path, keys)
    speeds = [(Path(name), read_speed(name)) for name in speed_files]
    streams = [(Path(name), read_stream_report(name, joined=True)) for name in stream_files]
    timings = []
    for name in timing_files:
        path = Path(name)
        if not path.is_file():
            raise FileNotFoundError(f"timing CSV {path} does not exist")
        rows = load_timing_file(path)
        if rows is None:
            raise ValueError(f"{path}: not a timing CSV (its header lacks phase and seconds)")
        timings += rows
    check_unique_timing_rows(timings)
    runs = join_runs([r for r, _, _ in records], timings)
    _join_files(records, speeds, "speed file", lambda speed: {"predict_fps": float(speed["fps"])})
    _join_files(records, streams, "stream file", stream_values)
    results = [{**keys, **{k: record[k] for k in METRIC_KEYS}, **extra,
                "train_time_s": run.train_time_s, "after_acquisition_s": run.after_acquisition_s}
               for (record, keys, extra), run in zip(records, runs)]
    per_class_path = Path(per_class_csv) if per_class_csv else Path(results_csv).with_name("per_class.csv")
    write_text(results_csv, _csv_text(RESULT_COLUMNS, results))
    write_text(per_class_path, _csv_text(PER_CLASS_COLUMNS, per_class))
    write_timing_csv(timings_csv, timings)
    return {"results": len(results), "per_class": len(per_class), "timings": len(timings)}


def _join_files(records: list[tuple[dict, dict, dict]], files: list[tuple[Path, dict[str, Any]]], what: str,
                values: Any) -> None:
    """Set `values(data)` in the record of each file's metrics: the metrics file of the same meta
    and model stem (the file's "meta" and "model"). Raises ValueError naming the file when no
    metrics file, or more than one, matches it, or a second file of its kind matches one."""
    by_identity: dict[str, list[dict[str, Any]]] = {}
    for record, keys, extra in records:
        by_identity.setdefault(identity(record["meta"], keys["model"]), []).append(extra)
    joined: set[int] = set()
    for path, data in files:
        matches = by_identity.get(identity(typed_meta(data["meta"], str(path)), data["model"]), [])
        if len(matches) != 1:
            raise ValueError(f"{path}: {len(matches)} metrics files of the same meta and model "
                             f"({data['model']}); expected one (give the metrics of every model the {what}s name)")
        if id(matches[0]) in joined:
            raise ValueError(f"{path}: a second {what} for {matches[0]['metrics_file']}")
        joined.add(id(matches[0]))
        matches[0].update(values(data))


def stream_values(data: Mapping[str, Any]) -> dict[str, Any]:
    """The STREAM_KEYS of a stream file's record."""
    return dict(zip(STREAM_KEYS, (data["rate_fps"], data["extraction_fps"], 1.0 if data["keeps_up"] else 0.0,
                                  data["last_frame_to_model_s"])))


def read_results_csv(path: str | os.PathLike) -> list[dict[str, Any]]:
    """The rows of a results.csv as metrics records ({"meta", the four mAPs, "model", "path", the
    optional fields of `fastsegm.reporting.scoring`}).

    `path` of a record is "FILE:LINE (model)", so later errors name the row. A table written before
    the optional columns existed reads them as empty. Raises FileNotFoundError for a missing file,
    ValueError naming the file (and line) for a missing column, a bad cell, or a table with no row.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"results table {path} does not exist (written by `fastsegm tabulate`)")
    with open(path, newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        header = list(reader.fieldnames or [])
        required = [c for c in RunMeta.FIELDS + ("model",) + METRIC_KEYS if c not in OPTIONAL_COLUMNS]
        missing = [c for c in required if c not in header]
        if missing:
            raise ValueError(f"{path}: not a results table; missing column(s) {missing}")
        records = []
        for line, row in enumerate(reader, start=2):
            where = f"{path}:{line}"
            record = {"meta": typed_meta({k: row.get(k, "") for k in RunMeta.FIELDS}, where),
                      "model": row["model"], "path": f"{where} ({row['model']})"}
            for key in METRIC_KEYS:
                record[key] = checked_percent(row[key], f"{where}: {key}")
            record.update(from_results_row(row, where))
            records.append(record)
    if not records:
        raise ValueError(f"{path}: the results table has no row")
    return records


def read_timings_csv(path: str | os.PathLike) -> list[dict[str, Any]]:
    """Typed rows of a timings.csv (TIMING_COLUMNS; no row is fine). Raises FileNotFoundError /
    ValueError naming the file and line."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"timings table {path} does not exist (written by `fastsegm tabulate`)")
    rows = load_timing_file(path)
    if rows is None:
        raise ValueError(f"{path}: not a timings table (its header lacks phase and seconds)")
    return rows


def read_provenance(path: str | os.PathLike) -> dict[str, Any]:
    """A provenance JSON object with its `path` added. Raises FileNotFoundError / ValueError."""
    from fastsegm.data.json_files import read_json

    data = read_json(path, "provenance file")
    if not isinstance(data, dict):
        raise ValueError(f"{path}: a provenance file is a JSON object (config, git_revision, versions, ...)")
    return {**data, "path": str(path)}


def load_tables(results_csv: str | os.PathLike, timings_csv: str | os.PathLike,
                provenance: Sequence[str | os.PathLike] = (), run: str | None = None,
                per_class_csv: str | os.PathLike | None = None) -> Collected:
    """What the report reads, from the tidy tables only (and optional provenance files).

    run: keep only that run's rows. per_class_csv: the per-class table (its APs and curves make
    the per-class and precision / recall figures; without it the report has none). Raises as the
    readers do.
    """
    source = f"`{results_csv}`, `{timings_csv}`" + (f" and `{per_class_csv}`" if per_class_csv else "")
    collected = Collected(source=source,
                          metrics=read_results_csv(results_csv), timings=read_timings_csv(timings_csv),
                          provenance=[read_provenance(p) for p in provenance],
                          per_class=read_per_class_csv(per_class_csv) if per_class_csv else [])
    return select_run(collected, run)
