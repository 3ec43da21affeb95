"""The pre-training learning curve: a pre-trained model file's loss records -> pretrain_curve.csv,
and how far the curve still fell over its last stretch (has pre-training plateaued?). Torch-free.

pretrain_curve.csv is long: one row per record, `split` "train" (the mean of a log_every window
of training steps, `iteration` its last step) or "val" (the mean validation losses after
`iteration` steps, every val_every steps and at the end), then the total `loss` and torchvision's
five components.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

from fastsegm.atomic import write_text

COMPONENTS = ("loss_objectness", "loss_rpn_box_reg", "loss_classifier", "loss_box_reg", "loss_mask")
CURVE_COLUMNS = ("split", "iteration", "loss", *COMPONENTS)
#: The last stretch of the curve whose fall `Plateau` measures: its final quarter of steps.
LAST_FRACTION = 0.25
#: A fall of the loss over the last stretch below this share counts as a plateau. The validation
#: curve has no sampling noise (the same images and sampler seeds at every point), so a fall is the
#: model's; the training windows of 10 steps of 4 images vary by about 5 % from one to the next
#: (tiny scale, seed 0, its last 200 steps), so their ends are means over SMOOTH windows.
PLATEAU_SHARE = 0.02
SMOOTH = {"train": 5, "val": 1}


def curve_rows(metadata: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The rows of pretrain_curve.csv from a pre-trained model file's metadata (train windows,
    then validation points, each in step order)."""
    rows = [{"split": "train", **record} for record in metadata.get("losses") or []]
    rows += [{"split": "val", **record} for record in metadata.get("val_curve") or []]
    return [{key: row.get(key) for key in CURVE_COLUMNS} for row in rows]


def write_curve_csv(path: str | os.PathLike, metadata: Mapping[str, Any]) -> None:
    """pretrain_curve.csv, atomically."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(CURVE_COLUMNS), lineterminator="\n")
    writer.writeheader()
    for row in curve_rows(metadata):
        writer.writerow({k: "" if v is None else v for k, v in row.items()})
    write_text(path, buffer.getvalue())


def read_curve_csv(path: str | os.PathLike) -> list[dict[str, Any]]:
    """The rows of a pretrain_curve.csv, typed. Raises FileNotFoundError, or ValueError naming the
    file and line for another header, an unknown split or a value that is not a number."""
    path = Path(path)
    with open(path, newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        if tuple(reader.fieldnames or ()) != CURVE_COLUMNS:
            raise ValueError(f"{path}: pre-training curve header {reader.fieldnames} != {list(CURVE_COLUMNS)}")
        rows = []
        for line, raw in enumerate(reader, start=2):
            if raw["split"] not in ("train", "val"):
                raise ValueError(f"{path}, line {line}: split must be train or val, got {raw['split']!r}")
            try:
                row = {"split": raw["split"], "iteration": int(raw["iteration"]),
                       **{k: float(raw[k]) if raw[k] != "" else None for k in ("loss", *COMPONENTS)}}
            except ValueError as error:
                raise ValueError(f"{path}, line {line}: {error}") from None
            if row["loss"] is None:
                raise ValueError(f"{path}, line {line}: no loss")
            rows.append(row)
    return rows


@dataclasses.dataclass(frozen=True)
class Plateau:
    """How much one split's loss still fell over the last LAST_FRACTION of the steps: from the
    records nearest the stretch's start (`start_iteration`, `start_loss`: the mean of SMOOTH
    records from there on) to the last ones (the mean of the last SMOOTH records)."""

    split: str
    start_iteration: int
    start_loss: float
    end_iteration: int
    end_loss: float

    @property
    def fall(self) -> float:
        """The relative fall, (start - end) / start (negative: the loss rose)."""
        return (self.start_loss - self.end_loss) / self.start_loss if self.start_loss else 0.0

    @property
    def plateaued(self) -> bool:
        return self.fall < PLATEAU_SHARE

    def sentence(self) -> str:
        verdict = "plateaued" if self.plateaued else "still falling"
        return (f"{self.split} loss {self.start_loss:.3f} at step {self.start_iteration} -> {self.end_loss:.3f} "
                f"at step {self.end_iteration} ({100 * self.fall:+.1f} % fall over the last "
                f"{100 * LAST_FRACTION:.0f} % of the steps): {verdict}")


def plateau(rows: Sequence[Mapping[str, Any]], split: str) -> Plateau | None:
    """The last stretch's fall of `split`'s loss; None with too few records of it (two ends of
    SMOOTH records each)."""
    points = sorted((int(r["iteration"]), float(r["loss"])) for r in rows if r["split"] == split)
    smooth = SMOOTH[split]
    if len(points) < 2 * smooth:
        return None
    last = points[-1][0]
    target = last - LAST_FRACTION * last
    first = min(range(len(points) - 2 * smooth + 1), key=lambda i: abs(points[i][0] - target))

    def mean(chunk: Sequence[tuple[int, float]]) -> float:
        return sum(loss for _, loss in chunk) / len(chunk)

    return Plateau(split, points[first][0], mean(points[first:first + smooth]), last, mean(points[-smooth:]))
