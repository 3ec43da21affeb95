"""The paper's tables (Tab. I-VI, App. C), a table of all methods and the stream setting, per dataset.

Each measured row (mean ± population std over trials, with the trial count, and the bootstrap
interval over test images where the metrics files carry one) is followed by the paper's row for
the method's role (see `fastsegm.reporting.methods`) on the dataset's real counterpart; a method
without a role (another head) has no paper row. The all-methods tables also print the pycocotools
cross-check beside the VOC07 columns. Labels and order come from the methods file. Rows without
data show "—"; missing trials are flagged in the Trials column and in the notes, never averaged
away silently.
"""

from __future__ import annotations

from typing import Any, Mapping

from fastsegm.reporting.cells import STREAM_VARIANT, Cell, ResultSet, Stat, nearest_point, stream_point, stream_time
from fastsegm.reporting.collect import METRIC_KEYS
from fastsegm.reporting.durations import format_hms
from fastsegm.reporting.intervals import interval_of
from fastsegm.reporting.methods import MAIN_ROLE, MethodTable
from fastsegm.reporting.published import paper_dataset, paper_label
from fastsegm.reporting.render import Table
from fastsegm.reporting.scoring import CI_KEYS, COCO_KEYS

METRIC_HEADERS = {"mAP50_bbox": "mAP50 bbox (%)", "mAP50_segm": "mAP50 segm (%)",
                  "mAP70_bbox": "mAP70 bbox (%)", "mAP70_segm": "mAP70 segm (%)"}
COCO_HEADERS = {key: f"COCO {key[5:].replace('_', ' ')} (%)" for key in COCO_KEYS}
COLUMNS = ["Method", "Source", "Trials", *METRIC_HEADERS.values(), "Train Time", "Train Time (s)"]
#: The all-methods tables: the COCO cross-check beside the VOC07 columns.
ALL_COLUMNS = COLUMNS[:7] + list(COCO_HEADERS.values()) + COLUMNS[7:]
STD_NOTE = "Mean ± population std (ddof = 0) over n trials."
CI_NOTE = ("[low, high]: percentile bootstrap 95 % interval over the test set (test images or whole videos "
           "redrawn: the scoring lines of the report), the mean of the trials' bounds (docs/evaluation.md).")
COCO_NOTE = ("COCO APs: pycocotools' AP at IoU 0.5 / 0.7 of the same predictions (101 recall points, continuous "
             "boxes), a cross-check of the VOC07 columns; '—' where the files were scored with --no-coco.")


def format_stat(stat: Stat, digits: int = 2) -> str:
    """"83.06 ± 0.92 (n=3)": mean ± std and the number of trials it is over ("83.06 (n=3)" when the
    std is unknown, "—" without data)."""
    if stat.mean is None:
        return "—"
    spread = "" if stat.std is None else f" ± {stat.std:.{digits}f}"
    return f"{stat.mean:.{digits}f}{spread} (n={stat.n})"


def format_metric(cell: Cell, key: str, digits: int = 2) -> str:
    """"83.06 ± 0.92 (n=3) [81.10, 84.95]": `format_stat` and the bootstrap interval when known."""
    text = format_stat(cell.stat(key), digits)
    bounds = interval_of(cell, key)
    return text if bounds is None or text == "—" else f"{text} [{bounds[0]:.{digits}f}, {bounds[1]:.{digits}f}]"


def _has_interval(cells: list[Cell | None]) -> bool:
    return any(c is not None and interval_of(c, k) is not None for c in cells for k in METRIC_KEYS)


def _record(table: str, dataset: str, name: str, label: str, source: str, cell: Cell | None) -> dict[str, Any]:
    record: dict[str, Any] = {"table": table, "dataset": dataset, "row": name, "label": label,
                              "source": source}
    record["trials"] = cell.n if cell else 0
    record["n_expected"] = cell.n_expected if cell else None
    record["missing_trials"] = " ".join(map(str, cell.missing_trials)) if cell else ""
    for key in METRIC_KEYS + COCO_KEYS + ("train_time_s", "after_acquisition_s"):
        stat = cell.stat(key) if cell else Stat(None, None, 0)
        record[f"{key}_mean"] = stat.mean
        record[f"{key}_std"] = stat.std
        record[f"{key}_n"] = stat.n
    for key in CI_KEYS:
        record[f"{key}_mean"] = cell.stat(key).mean if cell else None
    record["train_time_hms"] = format_hms(record["train_time_s_mean"]) if cell else "—"
    for field in ("n_B", "budget_s", "shuffle"):
        record[field] = cell.config.get(field) if cell else None
    record["note"] = cell.note if cell and cell.note != "paper" else ""
    return record


def _display(label: str, source: str, cell: Cell | None, coco: bool = False) -> list[str]:
    if cell is None:
        return [label, source, *(["—"] * (11 if coco else 7))]
    time = cell.stat("train_time_s")
    cross = [format_stat(cell.stat(k)) for k in COCO_KEYS] if coco else []
    return [label, source, cell.trials_label(), *(format_metric(cell, k) for k in METRIC_KEYS), *cross,
            format_hms(time.mean), format_stat(time, 1)]


def rows_table(name: str, title: str, dataset: str, row_names: list[str], measured: ResultSet,
               paper: ResultSet, published: Mapping[str, Any], methods: MethodTable, coco: bool = False) -> Table:
    """A table of the measured cells `row_names` on `dataset`, each followed by its role's paper row.

    coco: also print the pycocotools cross-check beside the VOC07 columns (the all-methods tables).
    """
    real = paper_dataset(published, dataset)
    rows, records, bold, notes = [], [], set(), [STD_NOTE]
    if _has_interval([measured.cell(dataset, row) for row in row_names]):
        notes.append(CI_NOTE)
    if coco:
        notes.append(COCO_NOTE)
    for row in row_names:
        cell, label, role = measured.cell(dataset, row), methods.label(row), methods.role_cell(row)
        if role == MAIN_ROLE:
            bold.add(len(rows))
        rows.append(_display(label, "this run", cell, coco))
        records.append(_record(name, dataset, row, label, "this run", cell))
        if real is not None and role is not None:
            paper_cell = paper.cell(real, role)
            rows.append(_display(label, "paper", paper_cell, coco))
            records.append(_record(name, real, role, label, "paper", paper_cell))
        if cell is not None and cell.missing_trials:
            notes.append(f"{label}: {cell.trials_label()}; its mean and std are over the trials present.")
        if cell is not None and cell.note:
            notes.append(f"{label}: {cell.note}.")
    if real is not None:
        notes.append(f"Paper rows: the paper's numbers on {paper_label(published, dataset)}; mean ± std over "
                     f"{published['trials']} runs on a {published['hardware']}; '—' where the paper has none.")
    return Table(name, title, ALL_COLUMNS if coco else COLUMNS, rows, records, notes, bold)


def all_cells(measured: ResultSet, dataset: str, methods: MethodTable) -> list[str]:
    """Every cell of `dataset` with data, and every cell the methods file configures, in table order."""
    names = set(measured.cells.get(dataset, {}))
    for method in methods.methods:
        names.update(methods.configured_cells(method.name))
    return sorted(names, key=methods.sort_key)


def paper_tables(measured: ResultSet, paper: ResultSet, published: Mapping[str, Any],
                 methods: MethodTable) -> list[Table]:
    """Every table of published.yaml for every dataset of the run compared with its paper dataset.

    The paper's rows are roles (`ours`, `full@no_shuffle`, ...): each shows the method playing it.
    A paper table whose dataset has no counterpart in the run is still written, for the real
    dataset, with "—" in every measured row. Also one `all_methods_{dataset}` table per dataset.
    """
    datasets = sorted(measured.cells)
    tables = []
    for table_id, spec in published["tables"].items():
        matching = [d for d in datasets if paper_dataset(published, d) == spec["dataset"]] or [spec["dataset"]]
        for dataset in matching:
            title = f"{spec['title']} ({spec['paper']}); this run: {dataset}"
            rows = [methods.cell_for_role(role) for role in spec["rows"]]
            tables.append(rows_table(f"{table_id}_{dataset}", title, dataset, rows, measured, paper,
                                     published, methods))
    for dataset in datasets:
        tables.append(rows_table(f"all_methods_{dataset}", f"All configurations of {dataset}", dataset,
                                 all_cells(measured, dataset, methods), measured, paper, published, methods,
                                 coco=True))
    return tables


STREAM_COLUMNS = ["Method", "Source", "Point", "Trials", "Time after acquisition (s)",
                  "mAP50 segm (%)", "mAP70 segm (%)"]


def _stream_row(label: str, source: str, cell: Cell | None) -> list[str]:
    if cell is None:
        return [label, source, *(["—"] * 5)]
    if cell.config.get("variant") == STREAM_VARIANT:
        rate = cell.stat("stream_rate_fps").mean
        point = f"stream at {'max' if rate is None else f'{rate:g}'} FPS, n_B = {cell.config.get('n_B')}"
        time = cell.stat("last_frame_to_model_s")
    elif cell.config.get("budget_s") is not None:
        point, time = f"budget {cell.config['budget_s']:g} s", cell.stat("after_acquisition_s")
    else:
        point = f"n_B = {cell.config.get('n_B')}" if cell.config.get("n_B") is not None else "—"
        time = cell.stat("after_acquisition_s")
    return [label, source, point, cell.trials_label(), format_stat(time, 1),
            format_metric(cell, "mAP50_segm"), format_metric(cell, "mAP70_segm")]


def _stream_note(label: str, cell: Cell | None) -> str | None:
    """What the stream run measured: its extraction's frames per second against the rate."""
    if cell is None or cell.config.get("variant") != STREAM_VARIANT:
        return None
    rate, fps, kept = (cell.stat(k) for k in ("stream_rate_fps", "stream_extraction_fps", "stream_kept_up"))
    keeping = ("kept up with the rate in every trial" if kept.mean == 1.0 else
               f"**fell behind the rate** in {round((1 - kept.mean) * kept.n)} of {kept.n} trials"
               if kept.mean is not None else "")
    return (f"{label} trained from a stream (`fastsegm stream`, docs/robot.md#stream-based-training): frames at "
            f"{'their read speed' if rate.mean is None else f'{rate.mean:g} FPS'}, features extracted while they "
            f"arrive at {format_stat(fps, 1)} FPS; extraction {keeping}. Its time is the wall time from the last "
            "frame to a ready model (median over trials for the comparison).")


def stream_table(dataset: str, measured: ResultSet, paper: ResultSet, published: Mapping[str, Any],
                 methods: MethodTable, n_B: int = 2) -> Table:
    """The stream setting (Sec. VII): Ours in the stream (its stream run, else its n_B point) and
    each baseline at its budget nearest in time.

    Measured rows are the methods file's baselines; the paper's, their roles.
    """
    real = paper_dataset(published, dataset)
    ours = methods.method_for(MAIN_ROLE)
    baselines = [m.name for m in methods.methods if m.kind == "baseline"]
    rows, records, points, streamed = [], [], [], None
    for source, results, ds, lookup in (("this run", measured, dataset, lambda n: n),
                                        ("paper", paper, real, methods.role_of)):
        if ds is None:
            continue
        point = stream_point(results, ds, lookup(ours), n_B)
        points.append(point)
        streamed = streamed or (point if source == "this run" else None)
        rows.append(_stream_row(methods.label(ours), source, point))
        records.append({**_record(f"stream_{dataset}", ds, lookup(ours), methods.label(ours), source, point),
                        "point": rows[-1][2]})
        t = stream_time(point) if point is not None else None
        for baseline in baselines:
            near = nearest_point(results.curves.get(ds, {}).get(lookup(baseline), []), t, "mAP50_segm") \
                if t is not None else None
            points.append(near)
            rows.append(_stream_row(methods.label(baseline), source, near))
            records.append({**_record(f"stream_{dataset}", ds, lookup(baseline), methods.label(baseline), source,
                                      near), "point": rows[-1][2]})
    notes = [STD_NOTE, f"{methods.label(ours)} at n_B = {n_B}; each baseline at the time budget whose time "
             "after acquisition is nearest it (extraction and stored-feature passes are absorbed in the acquisition)."]
    stream_note = _stream_note(methods.label(ours), streamed)
    if stream_note:
        notes.append(stream_note)
    if _has_interval(points):
        notes.append(CI_NOTE)
    if real is not None:
        notes.append(f"Paper rows: the paper's numbers on {paper_label(published, dataset)}; read from its "
                     "text (~), no std.")
        matches = published.get("full_matches_ours_after_s", {}).get(real)
        if matches is not None:
            notes.append(f"Paper: Mask R-CNN (full) needs ~{matches} s to match Ours.")
    return Table(f"stream_{dataset}", f"Stream setting on {dataset} (Sec. VII, Fig. 6-7)",
                 STREAM_COLUMNS, rows, records, notes, {0})
