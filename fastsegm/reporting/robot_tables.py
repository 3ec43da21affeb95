"""The robot setting's tables (Sec. VIII): false positives on new objects before and after they are
taught, and the accuracy cost of training on masks made from depth.

- `false_positive_table(dataset, rows)`: the rows of the incremental runs' false_positives.csv
  (`fastsegm.incremental.false_positives`), one line per update (mean ± std over trials) and a
  total, for the model before the update, after it, and after it with the old detectors kept.
- `depth_mask_table(dataset, measured, methods, summary)`: each method run on depth-derived masks
  (variant `depth_masks`) beside the same method on the true masks, the difference, and what the
  depth extraction kept (`depth_masks.json` of `fastsegm depth-masks`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping, Sequence

from fastsegm.reporting.cells import ResultSet, Stat
from fastsegm.reporting.collect import METRIC_KEYS
from fastsegm.reporting.methods import MethodTable
from fastsegm.reporting.render import Table
from fastsegm.reporting.tables import METRIC_HEADERS, STD_NOTE, format_metric, format_stat

FP_MODELS = ("before", "after", "after_no_retrain")
FP_COUNTS = tuple(f"{what}_{model}" for what in ("fp", "mislabelled") for model in FP_MODELS)
FP_COLUMNS = ["Update", "New classes", "Test images", "New objects", "Trials",
              "False positives: before", "after (old retrained)", "after (old kept)",
              "New objects named as old: before", "after (old retrained)", "after (old kept)"]
DEPTH_COLUMNS = ["Method", "Masks", "Trials", *METRIC_HEADERS.values()]
DEPTH_VARIANT = "depth_masks"


def robot_tables(datasets: Sequence[str], measured: ResultSet, methods: MethodTable,
                 false_positives: Sequence[Mapping[str, Any]], depth: Mapping[str, Mapping[str, Any]]) -> list[Table]:
    """The false-positive and depth-mask tables of every dataset that has them, in dataset order."""
    tables = []
    for dataset in datasets:
        tables += [t for t in (false_positive_table(dataset, false_positives),
                               depth_mask_table(dataset, measured, methods, depth.get(dataset))) if t is not None]
    return tables


def read_false_positives(paths: Sequence[str | os.PathLike]) -> list[dict[str, Any]]:
    """Every row of the given false_positives.csv files (each read and checked)."""
    from fastsegm.incremental.false_positives import read_false_positive_csv

    return [row for path in paths for row in read_false_positive_csv(path)]


def _count(values: list[int | None]) -> str:
    return format_stat(Stat.of(values), 1)


def false_positive_table(dataset: str, rows: Sequence[Mapping[str, Any]]) -> Table | None:
    """The false-positive experiment on `dataset` (None without rows)."""
    mine = [r for r in rows if r["dataset"] == dataset]
    if not mine:
        return None
    lines, records = [], []
    for step in sorted({r["step"] for r in mine}):
        trials = [r for r in mine if r["step"] == step]
        new = ";".join(str(c) for c in trials[0]["new_classes"])
        values = {key: [r[key] for r in trials] for key in FP_COUNTS}
        lines.append([str(step), new, str(trials[0]["images"]), _plain(trials[0]["objects"]), str(len(trials)),
                      *(_count(values[key]) for key in FP_COUNTS)])
        records.append(_fp_record(dataset, step, new, trials[0]["images"], trials[0]["objects"], len(trials), values))
    first_trial = [r for r in mine if r["trial"] == mine[0]["trial"]]
    images = sum(r["images"] for r in first_trial)
    objects = None if any(r["objects"] is None for r in first_trial) else sum(r["objects"] for r in first_trial)
    totals = {key: _trial_totals(mine, key) for key in FP_COUNTS}
    n = len(totals["fp_after"])
    lines.append(["all", "—", str(images), _plain(objects), str(n), *(_count(totals[key]) for key in FP_COUNTS)])
    records.append(_fp_record(dataset, "all", "", images, objects, n, totals))
    first = mine[0]
    notes = [STD_NOTE,
             "After each update of the incremental replay, the test images that show a class of the update are "
             "predicted by the model before the update, the updated model (the detectors of the classes it knew "
             "retrained with the new images' negatives, Alg. 3), and the updated model with those detectors put "
             "back as they were before (docs/incremental.md#false-positives). Counted among detections with a raw "
             f"score > {first['score_threshold']:g}: false positives, detections of a class known before the update "
             f"that match no object of their class (IoU >= {first['iou_threshold']:g}); new objects named as old, "
             "new objects whose best overlapping detection is of a class known before (Fig. 10's error).",
             _finding(totals, "fp", "false positives"), _finding(totals, "mislabelled", "new objects named as old")]
    return Table(f"false_positives_{dataset}", f"False positives on new objects, {dataset} (Sec. VIII, Fig. 10)",
                 FP_COLUMNS, lines, records, [n for n in notes if n])


def _plain(value: int | None) -> str:
    return "—" if value is None else str(value)


def _fp_record(dataset: str, step: Any, new: str, images: int, objects: int | None, trials: int,
               values: Mapping[str, list[int | None]]) -> dict[str, Any]:
    return {"table": f"false_positives_{dataset}", "dataset": dataset, "step": step, "new_classes": new,
            "images": images, "objects": objects, "trials": trials,
            **{f"{key}_mean": Stat.of(values[key]).mean for key in FP_COUNTS},
            **{f"{key}_std": Stat.of(values[key]).std for key in FP_COUNTS}}


def _trial_totals(rows: Sequence[Mapping[str, Any]], key: str) -> list[int | None]:
    """Per trial, the sum of `key` over its updates (None when an update has no count)."""
    totals = []
    for trial in sorted({r["trial"] for r in rows}):
        values = [r[key] for r in rows if r["trial"] == trial]
        totals.append(None if any(v is None for v in values) else sum(values))
    return totals


def _finding(totals: Mapping[str, list[int | None]], what: str, name: str) -> str:
    kept, retrained = Stat.of(totals[f"{what}_after_no_retrain"]).mean, Stat.of(totals[f"{what}_after"]).mean
    if kept is None or retrained is None:
        return ""
    if kept == 0:
        return f"With the old detectors kept as they were there were no {name} either."
    change = 100.0 * (kept - retrained) / kept
    verb = "removes" if change >= 0 else "adds"
    return (f"Retraining the old detectors with the new images' negatives {verb} {abs(change):.0f} % of the "
            f"{name} that keeping them leaves ({retrained:.1f} against {kept:.1f} over all updates, mean over "
            "trials).")


def read_depth_summaries(paths: Sequence[str | os.PathLike]) -> dict[str, dict[str, Any]]:
    """dataset -> the depth_masks.json of `fastsegm depth-masks`. Raises ValueError naming a file
    that is not one, or two files of one dataset."""
    from fastsegm.data.json_files import read_json

    found: dict[str, dict[str, Any]] = {}
    for name in paths:
        path = Path(name)
        data = read_json(path, "depth-mask summary")
        missing = [k for k in ("dataset", "frames", "kept", "dropped", "no_blob", "mean_iou")
                   if not isinstance(data, dict) or k not in data]
        if missing:
            raise ValueError(f"{path}: not a depth_masks.json of `fastsegm depth-masks` (no {missing})")
        if data["dataset"] in found:
            raise ValueError(f"{path}: a second depth-mask summary of dataset {data['dataset']!r}")
        found[data["dataset"]] = data
    return found


def depth_mask_table(dataset: str, measured: ResultSet, methods: MethodTable,
                     summary: Mapping[str, Any] | None) -> Table | None:
    """Each method of variant depth_masks on `dataset` beside its run on the true masks (None when
    none ran there)."""
    names = [m for m in methods.variants.get(DEPTH_VARIANT, [])
             if measured.cell(dataset, f"{m}@{DEPTH_VARIANT}") is not None]
    if not names:
        return None
    rows, records = [], []
    for name in names:
        true, depth = measured.cell(dataset, name), measured.cell(dataset, f"{name}@{DEPTH_VARIANT}")
        for masks, cell in (("true", true), ("from depth", depth)):
            rows.append([methods.label(name), masks, cell.trials_label() if cell else "—",
                         *(format_metric(cell, k) if cell else "—" for k in METRIC_KEYS)])
            records.append({"table": f"depth_masks_{dataset}", "dataset": dataset, "row": name, "masks": masks,
                            "trials": cell.n if cell else 0,
                            **{f"{k}_mean": cell.stat(k).mean if cell else None for k in METRIC_KEYS}})
        gap = [None if true is None or true.stat(k).mean is None or depth.stat(k).mean is None
               else depth.stat(k).mean - true.stat(k).mean for k in METRIC_KEYS]
        rows.append([methods.label(name), "difference", "—", *("—" if g is None else f"{g:+.2f}" for g in gap)])
        records.append({"table": f"depth_masks_{dataset}", "dataset": dataset, "row": name, "masks": "difference",
                        "trials": None, **{f"{k}_mean": g for k, g in zip(METRIC_KEYS, gap)}})
    notes = [STD_NOTE, "Both rows are scored on the same test images against the true masks; only the training "
             "masks differ (docs/robot.md#ground-truth-from-depth)."]
    if summary is not None:
        iou = summary.get("mean_iou")
        notes.append(f"The depth masks: {summary['frames']} frames, {summary['kept']} kept, {summary['dropped']} "
                     f"dropped by the coherence filter, {summary['no_blob']} without a blob; mean IoU with the true "
                     f"masks {'n/a' if iou is None else f'{iou:.3f}'}"
                     + (f" ({summary['mean_iou_kept']:.3f} over the kept frames)."
                        if summary.get("mean_iou_kept") is not None else "."))
    return Table(f"depth_masks_{dataset}", f"Training on masks from depth, {dataset} (Sec. VIII)",
                 DEPTH_COLUMNS, rows, records, notes)
