"""The trade-off figures (Fig. 6, 7): the four mAPs against the time after acquisition.

Each method over its n_B sweep or its time budgets; mean line and a band of ± one population std
over trials. `tradeoff_records` computes (with each curve's label and colour from the methods
file), `plot_tradeoff` draws (matplotlib, Agg backend), so a change of style never recomputes anything.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from fastsegm.atomic import atomic_path
from fastsegm.reporting.cells import ResultSet
from fastsegm.reporting.collect import METRIC_KEYS
from fastsegm.reporting.methods import MethodTable
from fastsegm.reporting.tables import METRIC_HEADERS


def tradeoff_records(results: ResultSet, dataset: str, methods: MethodTable) -> list[dict[str, Any]]:
    """One record per curve point of `dataset`: cell, label, colour, n_B / budget_s, time (mean,
    std, n), each mAP (mean, std, n).

    Curves in the methods file's order, points by time. Empty when the dataset has no curve.
    """
    records = []
    for name, points in sorted(results.curves.get(dataset, {}).items(), key=lambda kv: methods.sort_key(kv[0])):
        for cell in points:
            time = cell.stat("after_acquisition_s")
            record = {"dataset": dataset, "cell": name, "label": methods.label(name),
                      "color": methods.color(name), "n_B": cell.config.get("n_B"),
                      "budget_s": cell.config.get("budget_s"), "trials": cell.n,
                      "n_expected": cell.n_expected, "after_acquisition_s_mean": time.mean,
                      "after_acquisition_s_std": time.std, "after_acquisition_s_n": time.n, "note": cell.note}
            for key in METRIC_KEYS:
                stat = cell.stat(key)
                record[f"{key}_mean"], record[f"{key}_std"], record[f"{key}_n"] = stat.mean, stat.std, stat.n
            records.append(record)
    return records


def _save(fig: Any, path: Path, fmt: str) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=150, bbox_inches="tight")
    return path


def plot_tradeoff(records: list[dict[str, Any]], title: str, stem: str | Path) -> list[Path]:
    """Draw the four-panel trade-off figure of `records` to `stem`.png and `stem`.pdf (atomic).

    Raises ValueError when `records` is empty (there is nothing to plot).
    """
    if not records:
        raise ValueError(f"{stem}: no trade-off points to plot")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    stem = Path(stem)
    by_cell: dict[str, list[Mapping[str, Any]]] = {}
    for record in records:
        if record["after_acquisition_s_mean"] is not None:
            by_cell.setdefault(record["cell"], []).append(record)
    times = [r["after_acquisition_s_mean"] for r in records if r["after_acquisition_s_mean"]]
    log_x = bool(times) and min(times) > 0 and max(times) / min(times) > 20
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.5), sharex=True)
    for ax, key in zip(axes.flat, ("mAP50_bbox", "mAP50_segm", "mAP70_bbox", "mAP70_segm")):
        for name, points in by_cell.items():
            points = sorted(points, key=lambda r: r["after_acquisition_s_mean"])
            x = [p["after_acquisition_s_mean"] for p in points]
            y = [p[f"{key}_mean"] for p in points]
            spread = [p[f"{key}_std"] or 0.0 for p in points]
            colour = points[0].get("color")   # None: matplotlib's next colour
            line, = ax.plot(x, y, marker="o", markersize=3, label=points[0].get("label", name), color=colour)
            colour = line.get_color()
            ax.fill_between(x, [a - s for a, s in zip(y, spread)], [a + s for a, s in zip(y, spread)],
                            alpha=0.2, color=colour, linewidth=0)
        ax.set_title(METRIC_HEADERS[key])
        ax.set_ylabel("mAP (%)")
        ax.grid(True, alpha=0.3)
        if log_x:
            ax.set_xscale("log")
    for ax in axes[1]:
        ax.set_xlabel("time after acquisition (s)")
    axes[0, 0].legend(fontsize=8, loc="lower right")
    fig.suptitle(title)
    fig.tight_layout()
    try:
        return [_save(fig, stem.with_suffix(".png"), "png"), _save(fig, stem.with_suffix(".pdf"), "pdf")]
    finally:
        plt.close(fig)
