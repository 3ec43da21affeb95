"""The paper's tables (Tab. I-VI, App. C), a table of all methods and the stream setting, per dataset.

Each measured row (mean ± population std over trials) is followed by the paper's row for the same
method on the dataset's real counterpart. Rows without data show "—"; missing trials are flagged in
the Trials column and in the notes, never averaged away silently.
"""

from __future__ import annotations

from typing import Any, Mapping

from fastsegm.reporting.cells import BASELINES, Cell, ResultSet, Stat, nearest_point, stream_point
from fastsegm.reporting.collect import METRIC_KEYS
from fastsegm.reporting.durations import format_hms
from fastsegm.reporting.published import paper_dataset, paper_label
from fastsegm.reporting.render import Table

METHOD_LABELS = {"full": "Mask R-CNN (full)", "output_layers": "Mask R-CNN (output layers)",
                 "store_features": "Mask R-CNN (store features)", "ours": "Ours",
                 "ours_serial": "Ours Serial", "oos": "O-OS", "incremental": "Ours (incremental)"}
METHOD_ORDER = ("full", "output_layers", "store_features", "ours_serial", "ours", "oos", "incremental")
METRIC_HEADERS = {"mAP50_bbox": "mAP50 bbox (%)", "mAP50_segm": "mAP50 segm (%)",
                  "mAP70_bbox": "mAP70 bbox (%)", "mAP70_segm": "mAP70 segm (%)"}
COLUMNS = ["Method", "Source", "Trials", *METRIC_HEADERS.values(), "Train Time", "Train Time (s)"]
STD_NOTE = "Mean ± population std (ddof = 0) over trials."


def row_label(name: str) -> str:
    """Display label of a cell name, e.g. "full@no_shuffle" -> "1 epoch, no shuffling: Mask R-CNN (full)"."""
    method, _, variant = name.partition("@")
    label = METHOD_LABELS.get(method, method)
    if not variant:
        return label
    if method in BASELINES:
        prefix = {"one_epoch": "1 epoch", "no_shuffle": "1 epoch, no shuffling"}.get(variant, variant)
        return f"{prefix}: {label}"
    return f"{label} (no Stage-2 shuffle)" if variant == "no_shuffle" else f"{label} ({variant})"


def format_stat(stat: Stat, digits: int = 2) -> str:
    """"83.06 ± 0.92" ("83.06" when the std is unknown, "—" without data)."""
    if stat.mean is None:
        return "—"
    if stat.std is None:
        return f"{stat.mean:.{digits}f}"
    return f"{stat.mean:.{digits}f} ± {stat.std:.{digits}f}"


def _record(table: str, dataset: str, name: str, source: str, cell: Cell | None) -> dict[str, Any]:
    record: dict[str, Any] = {"table": table, "dataset": dataset, "row": name, "label": row_label(name),
                              "source": source}
    record["trials"] = cell.n if cell else 0
    record["n_expected"] = cell.n_expected if cell else None
    record["missing_trials"] = " ".join(map(str, cell.missing_trials)) if cell else ""
    for key in METRIC_KEYS + ("train_time_s", "after_acquisition_s"):
        stat = cell.stat(key) if cell else Stat(None, None, 0)
        record[f"{key}_mean"] = stat.mean
        record[f"{key}_std"] = stat.std
    record["train_time_hms"] = format_hms(record["train_time_s_mean"]) if cell else "—"
    for field in ("n_B", "budget_s", "shuffle"):
        record[field] = cell.config.get(field) if cell else None
    record["note"] = cell.note if cell and cell.note != "paper" else ""
    return record


def _display(name: str, source: str, cell: Cell | None) -> list[str]:
    if cell is None:
        return [row_label(name), source, *(["—"] * 7)]
    time = cell.stat("train_time_s")
    return [row_label(name), source, cell.trials_label(),
            *(format_stat(cell.stat(k)) for k in METRIC_KEYS), format_hms(time.mean), format_stat(time, 1)]


def rows_table(name: str, title: str, dataset: str, row_names: list[str], measured: ResultSet,
               paper: ResultSet, published: Mapping[str, Any]) -> Table:
    """A table of `row_names` on `dataset`: each measured row, then the paper's row beside it."""
    real = paper_dataset(published, dataset)
    rows, records, bold, notes = [], [], set(), [STD_NOTE]
    for row in row_names:
        cell = measured.cell(dataset, row)
        if row == "ours":
            bold.add(len(rows))
        rows.append(_display(row, "this run", cell))
        records.append(_record(name, dataset, row, "this run", cell))
        if real is not None:
            paper_cell = paper.cell(real, row)
            rows.append(_display(row, "paper", paper_cell))
            records.append(_record(name, real, row, "paper", paper_cell))
        if cell is not None and cell.missing_trials:
            notes.append(f"{row_label(row)}: {cell.trials_label()}; its mean and std are over the trials present.")
        if cell is not None and cell.note:
            notes.append(f"{row_label(row)}: {cell.note}.")
    if real is not None:
        notes.append(f"Paper rows: the paper's numbers on {paper_label(published, dataset)}; mean ± std over "
                     f"{published['trials']} runs on a {published['hardware']}; '—' where the paper has none.")
    return Table(name, title, COLUMNS, rows, records, notes, bold)


def _method_sort_key(name: str) -> tuple:
    method, _, variant = name.partition("@")
    rank = METHOD_ORDER.index(method) if method in METHOD_ORDER else len(METHOD_ORDER)
    return (rank, method, variant)


def paper_tables(measured: ResultSet, paper: ResultSet, published: Mapping[str, Any]) -> list[Table]:
    """Every table of published.yaml for every dataset of the run compared with its paper dataset.

    A paper table whose dataset has no counterpart in the run is still written, for the real
    dataset, with "—" in every measured row. Also one `all_methods_{dataset}` table per dataset.
    """
    datasets = sorted(measured.cells)
    tables = []
    for table_id, spec in published["tables"].items():
        matching = [d for d in datasets if paper_dataset(published, d) == spec["dataset"]] or [spec["dataset"]]
        for dataset in matching:
            title = f"{spec['title']} ({spec['paper']}); this run: {dataset}"
            tables.append(rows_table(f"{table_id}_{dataset}", title, dataset, list(spec["rows"]),
                                     measured, paper, published))
    for dataset in datasets:
        names = sorted(measured.cells[dataset], key=_method_sort_key)
        tables.append(rows_table(f"all_methods_{dataset}", f"All configurations of {dataset}", dataset,
                                 names, measured, paper, published))
    return tables


STREAM_COLUMNS = ["Method", "Source", "Point", "Trials", "Time after acquisition (s)",
                  "mAP50 segm (%)", "mAP70 segm (%)"]


def _stream_row(label: str, source: str, cell: Cell | None) -> list[str]:
    if cell is None:
        return [label, source, *(["—"] * 5)]
    if cell.config.get("budget_s") is not None:
        point = f"budget {cell.config['budget_s']:g} s"
    else:
        point = f"n_B = {cell.config.get('n_B')}" if cell.config.get("n_B") is not None else "—"
    return [label, source, point, cell.trials_label(), format_stat(cell.stat("after_acquisition_s"), 1),
            format_stat(cell.stat("mAP50_segm")), format_stat(cell.stat("mAP70_segm"))]


def stream_table(dataset: str, measured: ResultSet, paper: ResultSet, published: Mapping[str, Any],
                 n_B: int = 2, baselines: tuple[str, ...] = BASELINES) -> Table:
    """The stream setting (Sec. VII): Ours at n_B and each baseline at its budget nearest in time."""
    real = paper_dataset(published, dataset)
    rows, records = [], []
    for source, results, ds in (("this run", measured, dataset), ("paper", paper, real)):
        if ds is None:
            continue
        ours = stream_point(results, ds, "ours", n_B)
        rows.append(_stream_row("Ours", source, ours))
        records.append({**_record(f"stream_{dataset}", ds, "ours", source, ours), "point": rows[-1][2]})
        t = ours.stat("after_acquisition_s").mean if ours is not None else None
        for baseline in baselines:
            near = nearest_point(results.curves.get(ds, {}).get(baseline, []), t, "mAP50_segm") \
                if t is not None else None
            rows.append(_stream_row(row_label(baseline), source, near))
            records.append({**_record(f"stream_{dataset}", ds, baseline, source, near), "point": rows[-1][2]})
    notes = [STD_NOTE, f"Ours at n_B = {n_B}; each baseline at the time budget whose time after acquisition "
             "is nearest Ours' (extraction and stored-feature passes are absorbed in the acquisition)."]
    if real is not None:
        notes.append(f"Paper rows: the paper's numbers on {paper_label(published, dataset)}; read from its "
                     "text (~), no std.")
        matches = published.get("full_matches_ours_after_s", {}).get(real)
        if matches is not None:
            notes.append(f"Paper: Mask R-CNN (full) needs ~{matches} s to match Ours.")
    return Table(f"stream_{dataset}", f"Stream setting on {dataset} (Sec. VII, Fig. 6-7)",
                 STREAM_COLUMNS, rows, records, notes, {0})
