"""The pre-training figure and sentences: the FEATURE-TASK network's learning curve.

Its input is the run's pretrain_curve.csv (`fastsegm pretrain --curve-csv`,
fastsegm.models.pretrain_curve): the training loss of every log window and the validation loss
every val_every steps. The figure draws both against the step; the report states, per split, how
much the loss still fell over the last quarter of the steps, and whether that is a plateau.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

from fastsegm.models.pretrain_curve import PLATEAU_SHARE, plateau, read_curve_csv
from fastsegm.reporting.plotting import pyplot, save_figure

#: The figure's file stem inside the report's figures/ folder.
STEM = "pretrain_curve"


def plot_pretrain_curve(rows: Sequence[Mapping[str, Any]], title: str, stem: str | Path) -> list[Path]:
    """Draw the training and validation losses of `rows` to `stem`.png and .pdf (atomic).
    Raises ValueError when `rows` has no training record."""
    train = sorted((r["iteration"], r["loss"]) for r in rows if r["split"] == "train")
    val = sorted((r["iteration"], r["loss"]) for r in rows if r["split"] == "val")
    if not train:
        raise ValueError(f"{stem}: the pre-training curve has no training record")
    plt = pyplot()
    fig, axis = plt.subplots(figsize=(6.4, 4.0))
    axis.plot(*zip(*train), color="#7f7f7f", linewidth=1.0, label="training (mean of each log window)")
    if val:
        axis.plot(*zip(*val), color="#d62728", marker="o", linewidth=1.5, label="validation")
    axis.set_xlabel("step")
    axis.set_ylabel("total loss (torchvision's five)")
    axis.set_title(title)
    axis.grid(True, alpha=0.3)
    axis.legend()
    return save_figure(fig, stem)


def pretrain_section(curve_csv: str | Path | None, figures_dir: Path, out_dir: Path) -> tuple[list[str], list[str]]:
    """(report.md lines, written files relative to `out_dir`) of the pre-training section; with no
    curve (an imported network) a line that says so and no file."""
    lines = ["## Pre-training", ""]
    if curve_csv is None:
        return lines + ["No pre-training curve: the FEATURE-TASK network was imported, not trained in this run.", ""], []
    rows = read_curve_csv(curve_csv)
    files = [str(p.relative_to(out_dir)) for p in
             plot_pretrain_curve(rows, "FEATURE-TASK pre-training", figures_dir / STEM)]
    lines += [f"The learning curve of the FEATURE-TASK network (`{curve_csv}`). A loss that fell by less than "
              f"{100 * PLATEAU_SHARE:g} % over the last quarter of the steps counts as a plateau "
              "(docs/workflow.md#pre-training-curve).", ""]
    for split in ("val", "train"):
        found = plateau(rows, split)
        lines.append(f"- {found.sentence()}" if found else f"- {split}: too few records to tell")
    lines += ["", f"![pre-training curve](figures/{STEM}.png)", ""]
    return lines, files
