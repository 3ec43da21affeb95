"""What a fine-tuning run leaves in its folder.

OUT/model.pt            the selected model ("finetuned" model file; `fastsegm predict` reads it)
OUT/meta.json           its RunMeta (for `fastsegm evaluate --meta-json`)
OUT/budget_{b}s.pt      the model when the training clock reached budget b seconds (+ .meta.json)
OUT/one_epoch.pt        optional: the model after the first epoch, RunMeta variant "one_epoch" (+ .meta.json)
OUT/epochs.csv          per completed epoch: iteration, train seconds, mean loss, validation mAPs
OUT/timing.csv          timing rows (phases `finetune`, `store_features`) for the selected model
                        for every budget and for the one-epoch snapshot
OUT/models.json         written last: the index of the models above (fastsegm.model_index), named
                        `model`, `one_epoch`, `budget_{b}s` by their file stems
"""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from torch import nn

from fastsegm.atomic import atomic_open, write_json
from fastsegm.model_index import index_path, model_entry, write_models_index
from fastsegm.models.model_file import MODEL_PREFIX, save_model_file
from fastsegm.provenance import RunMeta
from fastsegm.model_index import budget_label
from fastsegm.timing import timing_row

EPOCH_COLUMNS = ("epoch", "iteration", "train_seconds", "loss",
                 "mAP50_bbox", "mAP50_segm", "mAP70_bbox", "mAP70_segm", "selected")


#: RunMeta variant of the one-epoch snapshot (the shuffling ablation's shuffled side, App. C).
ONE_EPOCH_VARIANT = "one_epoch"


def one_epoch_model_path(out_dir: str | os.PathLike) -> Path:
    """OUT/one_epoch.pt."""
    return Path(out_dir) / "one_epoch.pt"


def budget_model_path(out_dir: str | os.PathLike, budget: float) -> Path:
    """OUT/budget_{b}s.pt."""
    return Path(out_dir) / f"budget_{budget_label(budget)}s.pt"


def meta_path(model_path: str | os.PathLike) -> Path:
    """The RunMeta JSON beside a model file: model.pt -> meta.json, budget_5s.pt -> budget_5s.meta.json."""
    model_path = Path(model_path)
    if model_path.name == "model.pt":
        return model_path.with_name("meta.json")
    return model_path.with_name(model_path.stem + ".meta.json")


def save_finetuned(path: str | os.PathLike, model: nn.Module | Mapping[str, Any],
                   metadata: Mapping[str, Any]) -> Path:
    """Write a "finetuned" model file of `model` (or a state dict) and its RunMeta JSON beside it.

    metadata must hold `preset` (the record `fastsegm.models.presets.build_from_record` reads, with
    the TARGET class count) and `meta` (RunMeta fields).
    """
    state = model.state_dict() if isinstance(model, nn.Module) else model
    path = save_model_file(path, "finetuned", {MODEL_PREFIX + k: v for k, v in state.items()},
                           {**metadata, "complete": True})
    write_json(meta_path(path), RunMeta.from_dict(metadata["meta"]).to_dict())
    return path


def write_epochs_csv(path: str | os.PathLike, rows: Iterable[Mapping[str, Any]],
                     selected: int | None) -> None:
    """epochs.csv: one row per completed epoch; `selected` marks the kept epoch (1-based)."""
    with atomic_open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=EPOCH_COLUMNS)
        writer.writeheader()
        for row in rows:
            values = {k: row.get(k) for k in EPOCH_COLUMNS}
            values["selected"] = int(row["epoch"] == selected)
            writer.writerow({k: ("" if v is None else v) for k, v in values.items()})


def timing_rows(meta: RunMeta, finetune_seconds: float, images: int, store_seconds: float | None,
                store_images: int | None, device: str, *, finetune_cpu_seconds: float | None = None,
                store_cpu_seconds: float | None = None, threads: int | None = None) -> list[dict[str, Any]]:
    """The timing rows of one measured model: `store_features` (when the run stored maps) then
    `finetune`. n_images: images trained on (finetune), images stored (store_features); the CPU
    seconds of each and torch's threads (None where not recorded)."""
    rows = []
    if store_seconds is not None:
        rows.append(timing_row(meta, "store_features", store_seconds, store_images, device, store_cpu_seconds,
                               threads))
    rows.append(timing_row(meta, "finetune", finetune_seconds, images, device, finetune_cpu_seconds, threads))
    return rows


def write_index(out_dir: str | os.PathLike, selected: tuple[Path, RunMeta],
                one_epoch: tuple[Path, RunMeta] | None,
                budgets: Sequence[tuple[Path, RunMeta]]) -> Path:
    """OUT/models.json of a finished run: the selected model, the one-epoch snapshot (when saved),
    then each budget's model, each with its RunMeta. Returns the index path."""
    models = [selected, *([one_epoch] if one_epoch is not None else []), *budgets]
    return write_models_index(out_dir, [model_entry(out_dir, path, "finetuned", meta) for path, meta in models])
