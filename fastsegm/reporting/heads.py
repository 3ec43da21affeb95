"""The heads comparison: every kernel-head method (FALKON, ridge, memory_bank, a plugin's head) side
by side on the same features, splits and clocks (docs/heads.md).

`heads_table`: one row per (kernel-head method, dataset) at its benchmark configuration: head,
trials, the four mAPs, Train Time, time after acquisition, predict FPS (test images per second of
the model alone, `fastsegm.evaluation.prediction_speed`), the heads' own fit time (the rpn,
detection and segmentation phases, where the heads differ; extraction and the rest are shared)
and the mAP50 segm gap to the FALKON method of the same protocol, all mean ± population std over
trials. It is written whenever the run has a kernel-head method, FALKON alone included, so its
columns do not depend on how many heads ran. `heads_figure_records` / `plot_heads`: mAP50 segm
against Train Time, one marker per head, the Mask R-CNN baselines beside them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fastsegm.reporting.cells import Cell, ResultSet, Stat, cell_name
from fastsegm.reporting.collect import METRIC_KEYS
from fastsegm.reporting.methods import PAPER_HEAD, MethodTable
from fastsegm.reporting.render import Table
from fastsegm.reporting.runs import Run
from fastsegm.reporting.tables import METRIC_HEADERS, STD_NOTE, format_stat

#: The phases in which the heads themselves are fitted (fastsegm.timing.PHASES).
HEAD_FIT_PHASES = ("rpn", "detection", "segmentation")
COLUMNS = ["Dataset", "Method", "Head", "Trials", *METRIC_HEADERS.values(), "Train Time (s)",
           "Time after acquisition (s)", "Predict FPS", "Heads' fit (s)", "mAP50 segm − FALKON's"]
#: Markers of the figure, per head; other heads take "D", the baselines "x".
MARKERS = {PAPER_HEAD: "o", "ridge": "s", "memory_bank": "^"}


def _head_methods(methods: MethodTable) -> list[str]:
    return [m.name for m in methods.methods if m.kind == "protocol"]


def _cell_runs(runs: list[Run], cell: Cell) -> list[Run]:
    """The runs a benchmark cell summarises (same dataset, cell, n_B and budget)."""
    return [run for run in runs if run.meta["dataset"] == cell.dataset and cell_name(run.meta) == cell.name
            and run.meta.get("n_B") == cell.config.get("n_B")
            and run.meta.get("budget_s") == cell.config.get("budget_s")]


def _fit_stat(runs: list[Run]) -> Stat:
    return Stat.of(sum(run.phases[p] for p in HEAD_FIT_PHASES if p in run.phases)
                   if any(p in run.phases for p in HEAD_FIT_PHASES) else None for run in runs)


def _falkon_counterpart(name: str, methods: MethodTable) -> str | None:
    """The FALKON method of the same protocol (the paper's role holder first), if the table has one."""
    entry = methods.get(name)
    if entry is None:
        return None
    twins = [m.name for m in methods.methods if m.kind == "protocol" and m.target == entry.target
             and (m.head or PAPER_HEAD) == PAPER_HEAD]
    return (sorted(twins, key=lambda n: n != entry.target) or [None])[0]


def heads_table(measured: ResultSet, runs: list[Run], methods: MethodTable) -> Table | None:
    """The heads table (module doc); None when no kernel-head method has a scored cell."""
    rows, records = [], []
    for dataset in sorted(measured.cells):
        for name in _head_methods(methods):
            cell = measured.cell(dataset, name)
            if cell is None:
                continue
            head = methods.get(name).head or PAPER_HEAD
            fit = _fit_stat(_cell_runs(runs, cell))
            twin_name = _falkon_counterpart(name, methods)
            twin = measured.cell(dataset, twin_name) if twin_name and twin_name != name else None
            gap = None
            if twin is not None and cell.stat("mAP50_segm").mean is not None and twin.stat("mAP50_segm").mean is not None:
                gap = cell.stat("mAP50_segm").mean - twin.stat("mAP50_segm").mean
            record: dict[str, Any] = {"dataset": dataset, "method": name, "label": methods.label(name),
                                      "head": head, "trials": cell.n, "n_B": cell.config.get("n_B")}
            for key in (*METRIC_KEYS, "train_time_s", "after_acquisition_s", "predict_fps"):
                stat = cell.stat(key)
                record.update({f"{key}_mean": stat.mean, f"{key}_std": stat.std, f"{key}_n": stat.n})
            record.update({"head_fit_s_mean": fit.mean, "head_fit_s_std": fit.std, "head_fit_s_n": fit.n,
                           "falkon_method": twin_name if twin is not None else None,
                           "mAP50_segm_gap_to_falkon": gap})
            records.append(record)
            rows.append([dataset, methods.label(name), head, cell.trials_label(),
                         *(format_stat(cell.stat(k)) for k in METRIC_KEYS),
                         format_stat(cell.stat("train_time_s"), 1), format_stat(cell.stat("after_acquisition_s"), 1),
                         format_stat(cell.stat("predict_fps"), 1), format_stat(fit, 2),
                         "—" if gap is None else f"{gap:+.2f}"])
    if not rows:
        return None
    notes = [STD_NOTE, "Every head is fitted on the same features, splits and Minibootstrap batches (a head that "
             "mines no hard negatives, the training-free memory bank by default, in one fit on all of them, "
             "docs/heads.md#memory-bank); 'Heads' fit' is the "
             "sum of the rpn, detection and segmentation phases, where the heads differ (extraction and "
             "Stage 2 are shared). The last column: mean mAP50 segm minus that of the FALKON method of the "
             "same protocol on the dataset. Predict FPS: test images per second of the model alone (its "
             "network's backbone pass counted in full), measured while other jobs ran beside it.",
             f"Only the {PAPER_HEAD} rows play the paper's roles in the claims."]
    return Table("heads", "Heads side by side (benchmark configuration)", COLUMNS, rows, records, notes,
                 {i for i, r in enumerate(records) if r["head"] == PAPER_HEAD})


def heads_figure_records(measured: ResultSet, methods: MethodTable) -> list[dict[str, Any]]:
    """One record per (dataset, kernel-head method or baseline) benchmark cell: label, colour,
    head (None for a baseline), marker, Train Time and mAP50 segm (mean, std, n)."""
    records = []
    for dataset in sorted(measured.cells):
        for method in methods.methods:
            cell = measured.cell(dataset, method.name)
            if cell is None or method.kind not in ("protocol", "baseline"):
                continue
            head = (method.head or PAPER_HEAD) if method.kind == "protocol" else None
            time, segm = cell.stat("train_time_s"), cell.stat("mAP50_segm")
            records.append({"dataset": dataset, "cell": method.name, "label": method.label, "color": method.color,
                            "kind": method.kind, "head": head,
                            "marker": "x" if head is None else MARKERS.get(head, "D"),
                            "train_time_s_mean": time.mean, "train_time_s_std": time.std, "train_time_s_n": time.n,
                            "mAP50_segm_mean": segm.mean, "mAP50_segm_std": segm.std, "mAP50_segm_n": segm.n})
    return records


def plot_heads(records: list[dict[str, Any]], stem: str | Path) -> list[Path]:
    """mAP50 segm against Train Time, one panel per dataset, to `stem`.png / .pdf (atomic).

    Raises ValueError when no record has both numbers.
    """
    from fastsegm.reporting.plotting import legend_below, pyplot, save_figure

    shown = [r for r in records if r["train_time_s_mean"] is not None and r["mAP50_segm_mean"] is not None]
    if not shown:
        raise ValueError(f"{stem}: no head or baseline with both a Train Time and a mAP50 segm")
    plt = pyplot()
    datasets = sorted({r["dataset"] for r in shown})
    fig, axes = plt.subplots(1, len(datasets), figsize=(5.5 * len(datasets), 4.2), squeeze=False)
    for ax, dataset in zip(axes[0], datasets):
        points = [r for r in shown if r["dataset"] == dataset]
        for r in points:
            ax.errorbar([r["train_time_s_mean"]], [r["mAP50_segm_mean"]],
                        xerr=[[r["train_time_s_std"] or 0.0]] * 2 if r["train_time_s_std"] else None,
                        yerr=[[r["mAP50_segm_std"] or 0.0]] * 2 if r["mAP50_segm_std"] else None,
                        marker=r["marker"], markersize=8, linestyle="none", capsize=3, color=r["color"],
                        label=r["label"] + ("" if r["head"] is None else f" [{r['head']}]"))
        times = [r["train_time_s_mean"] for r in points]
        if min(times) > 0 and max(times) / min(times) > 20:
            ax.set_xscale("log")  # a training-free head and a fine-tuned baseline are decades apart
        ax.set_title(dataset)
        ax.set_xlabel("Train Time (s)")
        ax.set_ylabel("mAP50 segm (%)")
        ax.grid(True, alpha=0.3)
    fig.suptitle("Heads against the baselines: mAP50 segm vs Train Time (mean ± std over trials)")
    fig.tight_layout()
    legend_below(fig, axes[0])
    return save_figure(fig, stem)
