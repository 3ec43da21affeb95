"""Timing summaries: seconds per phase, extraction frame rate, train time and time after acquisition.

All three are tidy tables over the runs of a report (mean ± population std over trials), written as
CSV under timings/ and shown in report.md. The phases are fastsegm.timing.PHASES, in its order.
Each phase also shows the conditions it ran in: torch's threads, CPU / (wall x threads), and a
*loaded* flag where the process had a CPU for under half the phase's wall time
(fastsegm.timing.is_loaded); rows from files without CPU time are not checked ("—").
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any, Mapping

from fastsegm.reporting.cells import Stat, cell_name
from fastsegm.reporting.methods import MethodTable
from fastsegm.reporting.render import Table
from fastsegm.reporting.runs import Run
from fastsegm.reporting.tables import format_stat
from fastsegm.timing import ACQUISITION_PHASES, LOADED_CPU_FRACTION, PASS_PHASES, PHASES

CONFIG_FIELDS = ("method", "head", "variant", "n_B", "budget_s", "shuffle")
LOADED_NOTE = (f"Loaded: the process ran on a CPU for under {LOADED_CPU_FRACTION:g} of the phase's wall time "
               f"(CPU / (wall × threads) < {LOADED_CPU_FRACTION:g} / threads), which CPU-bound work on an idle "
               "machine never does: other jobs shared its cores (or it waited for the disk), and its time is "
               "longer than the method needs. '—': not checked (no CPU time in the row, or a CUDA device).")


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
        phases.sort(key=PHASES.index)  # every phase is in PHASES (collect checks it)
        for phase in phases:
            present = [run for run in group if phase in run.phases]
            stat = Stat.of(run.phases[phase] for run in present)
            use = Stat.of(run.utilisation(phase) for run in present)
            threads = sorted({run.phase_threads.get(phase) for run in present} - {None})
            flags = [run.loaded(phase) for run in present]
            record = {**_config_cells(key), "cell": cell_name(group[0].meta), "phase": phase,
                      **_stat_columns("seconds", stat), "n_expected": n_expected,
                      "absorbed_in_acquisition": phase in ACQUISITION_PHASES,
                      "cpu_seconds_mean": Stat.of(run.phase_cpu.get(phase) for run in present).mean,
                      "threads": " ".join(map(str, threads)), **_stat_columns("utilisation", use),
                      "loaded_trials": sum(f is True for f in flags),
                      "checked_trials": sum(f is not None for f in flags)}
            records.append(record)
            rows.append([key[0], methods.label(record["cell"]), _point(record), phase,
                         format_stat(stat, 2), f"{stat.n}" + (f" of {n_expected}" if n_expected else ""),
                         "–".join(map(str, (threads[0], threads[-1]) if len(threads) > 1 else threads)) or "—",
                         format_stat(use, 2), _loaded_cell(record["loaded_trials"], record["checked_trials"])])
    return Table("phases", "Seconds per phase",
                 ["Dataset", "Method", "Point", "Phase", "Seconds", "Trials", "Threads", "CPU / (wall × threads)",
                  "Loaded"], rows, records, ["Mean ± population std (ddof = 0) over trials.", LOADED_NOTE])


def _loaded_cell(loaded: int, checked: int) -> str:
    """"**loaded** (1 of 3 trials)", "no", or "—" when no trial could be checked."""
    if not checked:
        return "—"
    return f"**loaded** ({loaded} of {checked} trials)" if loaded else "no"


def loaded_phases(group: list[Run]) -> str:
    """The phases flagged as loaded in any run of `group`: "rpn (1 of 3), ..."; "none"; or "—"
    when no phase of any run could be checked."""
    checked = any(run.loaded(phase) is not None for run in group for phase in run.phases)
    counts: dict[str, int] = {}
    for run in group:
        for phase in run.loaded_phases:
            counts[phase] = counts.get(phase, 0) + 1
    if not checked:
        return "—"
    return ", ".join(f"{phase} ({n} of {len(group)})" for phase, n in counts.items()) or "none"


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
                  **_stat_columns("train_time_s", train), "train_time_s_median": train.median,
                  **_stat_columns("after_acquisition_s", after), "after_acquisition_s_median": after.median,
                  **_stat_columns("mAP50_segm", segm), "n_expected": n_expected,
                  "trials_with_metrics": len({run.meta["trial"] for run in group}),
                  "loaded_phases": loaded_phases(group)}
        records.append(record)
        rows.append([key[0], methods.label(record["cell"]), _point(record), format_stat(train, 1),
                     format_stat(after, 1), format_stat(segm, 2),
                     f"{record['trials_with_metrics']}" + (f" of {n_expected}" if n_expected else ""),
                     record["loaded_phases"]])
    notes = ["Train Time = all phases (" + ", ".join(PHASES) + ", those a run has); time after acquisition = "
             "all phases but " + " and ".join(ACQUISITION_PHASES) + " (Sec. VII). Mean ± population std over "
             "trials; the claims compare times by their median over trials.", LOADED_NOTE]
    return Table("time_after_acquisition", "Train Time and time after acquisition",
                 ["Dataset", "Method", "Point", "Train Time (s)", "After acquisition (s)", "mAP50 segm (%)",
                  "Trials", "Loaded phases"], rows, records, notes)
