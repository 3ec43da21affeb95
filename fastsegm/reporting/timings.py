"""Timing summaries: seconds per phase, extraction frame rate, train time and time after acquisition.

All three are tidy tables over the runs of a report (mean ± population std over trials), written as
CSV under timings/ and shown in report.md.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any, Mapping

from fastsegm.reporting.cells import Stat, cell_name
from fastsegm.reporting.methods import MethodTable
from fastsegm.reporting.render import Table
from fastsegm.reporting.runs import ACQUISITION_PHASES, Run
from fastsegm.reporting.tables import format_stat

CONFIG_FIELDS = ("method", "head", "variant", "n_B", "budget_s", "shuffle")
#: Phases that pass over the images, whose images per second are worth reporting.
PASS_PHASES = ("extraction", "extraction_serial", "store_features")
PHASE_ORDER = ("extraction", "extraction_serial", "statistics", "rpn", "detection", "segmentation",
               "store_features", "finetune")


def _by_config(runs: list[Run], methods: MethodTable) -> dict[tuple, list[Run]]:
    """Runs grouped by dataset and configuration; datasets sorted, methods in the methods file's order."""
    groups: dict[tuple, list[Run]] = defaultdict(list)
    for run in runs:
        groups[(run.meta["dataset"],) + tuple(run.meta.get(f) for f in CONFIG_FIELDS)].append(run)

    def order(item: tuple[tuple, list[Run]]) -> tuple:
        key, group = item
        return (key[0], methods.sort_key(cell_name(group[0].meta)),
                tuple("" if v is None else str(v) for v in key[1:]))

    return dict(sorted(groups.items(), key=order))


def _config_cells(key: tuple) -> dict[str, Any]:
    return dict(zip(("dataset",) + CONFIG_FIELDS, key))


def _stat_columns(prefix: str, stat: Stat) -> dict[str, Any]:
    return {f"{prefix}_mean": stat.mean, f"{prefix}_std": stat.std, f"{prefix}_n": stat.n}


def phase_table(runs: list[Run], n_expected: int | None, methods: MethodTable) -> Table:
    """Seconds per phase of every configuration (the phases its runs have, in pipeline order)."""
    records, rows = [], []
    for key, group in _by_config(runs, methods).items():
        phases: list[str] = []
        for run in group:
            phases.extend(p for p in run.phases if p not in phases)
        phases.sort(key=lambda p: (PHASE_ORDER.index(p) if p in PHASE_ORDER else len(PHASE_ORDER), p))
        for phase in phases:
            stat = Stat.of(run.phases.get(phase) for run in group)
            record = {**_config_cells(key), "cell": cell_name(group[0].meta), "phase": phase,
                      **_stat_columns("seconds", stat), "n_expected": n_expected,
                      "absorbed_in_acquisition": phase in ACQUISITION_PHASES}
            records.append(record)
            rows.append([key[0], methods.label(record["cell"]), _point(record), phase,
                         format_stat(stat, 2), f"{stat.n}" + (f" of {n_expected}" if n_expected else "")])
    return Table("phases", "Seconds per phase", ["Dataset", "Method", "Point", "Phase", "Seconds", "Trials"],
                 rows, records, ["Mean ± population std (ddof = 0) over trials."])


def _point(record: Mapping[str, Any]) -> str:
    if record.get("budget_s") is not None:
        return f"budget {record['budget_s']:g} s"
    return f"n_B = {record['n_B']}" if record.get("n_B") is not None else "—"


def extraction_fps_table(timings: list[dict[str, Any]], published: Mapping[str, Any],
                         methods: MethodTable) -> Table:
    """Images per second of each pass over the images (extraction, Serial's 2nd pass, stored maps).

    Read from the raw timing rows (a shared extraction counts once per trial, not once per n_B);
    rows without n_images are skipped. The paper's frame rate of the method's role (YCB-Video, Ours:
    14.7 FPS) is printed beside.
    """
    groups: dict[tuple, list[float]] = defaultdict(list)
    seen: set[tuple] = set()
    for row in timings:
        if row["phase"] not in PASS_PHASES or not row["n_images"] or row["seconds"] <= 0:
            continue
        trial_key = (row["dataset"], row["method"], row["variant"], row["phase"], row["trial"], row["n_B"],
                     row["budget_s"], row["shuffle"])
        if trial_key in seen:
            continue
        seen.add(trial_key)
        groups[(row["dataset"], row["method"], row["variant"], row["phase"])].append(row["n_images"] / row["seconds"])
    records, rows = [], []
    def order(item: tuple[tuple, list[float]]) -> tuple:
        (dataset, method, variant, phase), _ = item
        return (dataset, methods.sort_key(method if variant is None else f"{method}@{variant}"), phase)

    for (dataset, method, variant, phase), values in sorted(groups.items(), key=order):
        stat = Stat.of(values)
        real = published["counterparts"].get(dataset)
        role = methods.role_of(method) if variant is None else None
        paper_fps = published.get("extraction_fps", {}).get(real, {}).get(role) if phase == "extraction" else None
        records.append({"dataset": dataset, "method": method, "variant": variant, "phase": phase,
                        **_stat_columns("fps", stat), "paper_fps": paper_fps,
                        "paper_dataset": real if paper_fps is not None else None,
                        "stream_fps_paper": published.get("stream_fps")})
        rows.append([dataset, methods.label(method if variant is None else f"{method}@{variant}"), phase,
                     format_stat(stat, 1), "—" if paper_fps is None else f"{paper_fps:g} ({real})"])
    notes = ["Images per second of the pass (n_images / seconds), mean ± population std over trials.",
             f"The paper's training stream arrives at {published.get('stream_fps')} FPS; a pass faster than "
             "the stream is absorbed in the acquisition."]
    return Table("extraction_fps", "Extraction frame rate", ["Dataset", "Method", "Phase", "FPS", "Paper FPS"],
                 rows, records, notes)


def after_acquisition_table(runs: list[Run], n_expected: int | None, methods: MethodTable) -> Table:
    """Train Time and time after acquisition (the stream setting) of every configuration."""
    records, rows = [], []
    for key, group in _by_config(runs, methods).items():
        train = Stat.of(run.train_time_s for run in group)
        after = Stat.of(run.after_acquisition_s for run in group)
        segm = Stat.of(run.metrics["mAP50_segm"] for run in group)
        record = {**_config_cells(key), "cell": cell_name(group[0].meta),
                  **_stat_columns("train_time_s", train), **_stat_columns("after_acquisition_s", after),
                  **_stat_columns("mAP50_segm", segm), "n_expected": n_expected,
                  "trials_with_metrics": len({run.meta["trial"] for run in group})}
        records.append(record)
        rows.append([key[0], methods.label(record["cell"]), _point(record), format_stat(train, 1),
                     format_stat(after, 1), format_stat(segm, 2),
                     f"{record['trials_with_metrics']}" + (f" of {n_expected}" if n_expected else "")])
    notes = ["Train Time = all phases; time after acquisition = all phases but "
             + " and ".join(ACQUISITION_PHASES) + " (Sec. VII). Mean ± population std over trials."]
    return Table("time_after_acquisition", "Train Time and time after acquisition",
                 ["Dataset", "Method", "Point", "Train Time (s)", "After acquisition (s)", "mAP50 segm (%)",
                  "Trials"], rows, records, notes)
