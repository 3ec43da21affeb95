"""Score every prediction of one training folder: models.json -> metrics/{name}.json per model.

A training folder (`results/{run}/{dataset}/{method}/{variant}/trial{t}/`) holds `models/models.json`
(the index of its models, each with its RunMeta), `predictions/{name}.json` (COCO results, one per
model) and gets `metrics/{name}.json`, one per model, each the same METRICS.json as the single-file
`fastsegm evaluate --gt --pred --out --meta-json` writes. The ground truth is read and checked once
for the whole folder. Torch-free: this runs in the DAG's evaluation jobs, which never load a model.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)


def folder_jobs(models_index: str | os.PathLike, pred_dir: str | os.PathLike,
                out_dir: str | os.PathLike) -> list[tuple[str, dict[str, Any], Path, Path]]:
    """(name, meta, prediction path, metrics path) of every model of the index, checked up front.

    Every check happens before any scoring, so a bad folder fails in a second, not after scoring
    half of it. The index is read by `fastsegm.model_index.read_models_index` (which also checks
    that entries are complete, names unique and model files present). Raises FileNotFoundError
    naming the missing prediction file(s), ValueError naming the index and entry for a meta field of
    the wrong type or a name that is not a plain file stem (it names the output files).
    """
    from fastsegm.evaluation.commands import check_meta
    from fastsegm.model_index import read_models_index

    entries = read_models_index(models_index)
    if not entries:
        raise ValueError(f"{models_index}: the models index lists no model; nothing to evaluate")
    jobs, missing = [], []
    for i, entry in enumerate(entries):
        name, meta = entry["name"], dict(entry["meta"])
        where = f"{models_index}: models[{i}] ({name})"
        if Path(name).name != name or name.startswith("."):
            raise ValueError(f"{where}: name must be a file stem (no folder, no leading dot)")
        try:
            check_meta(meta)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
        pred = Path(pred_dir) / f"{name}.json"
        if not pred.is_file():
            missing.append(str(pred))
        jobs.append((name, meta, pred, Path(out_dir) / f"{name}.json"))
    if missing:
        raise FileNotFoundError(f"{models_index}: no prediction file for {len(missing)} model(s): "
                                f"{', '.join(missing)}")
    return jobs


def evaluate_folder(gt: str | os.PathLike, models_index: str | os.PathLike, pred_dir: str | os.PathLike,
                    out_dir: str | os.PathLike, box_convention: str | None = None, coco: bool = True,
                    progress: bool = True, **scoring: Any) -> dict[str, dict[str, Any]]:
    """Score `pred_dir/{name}.json` of every model of `models_index`; write `out_dir/{name}.json`.

    gt: the test set's COCO instances JSON, read once. Each metrics file is written atomically as
    soon as it is scored, with the index entry's meta. scoring: `evaluate`'s ap_convention,
    bootstrap, bootstrap_seed and bootstrap_unit (one value for every model, so their intervals
    share the resamples). Returns name -> metrics dict.
    Raises FileNotFoundError / ValueError (naming the file and entry) for bad input; nothing is
    written when the index or the folder is bad, or the ground truth cannot be redrawn as asked.
    """
    from fastsegm.atomic import write_json
    from fastsegm.evaluation.bootstrap import DEFAULT_RESAMPLES
    from fastsegm.evaluation.evaluate import bootstrap_groups, evaluate, resolve_box_convention
    from fastsegm.evaluation.ground_truth import load_ground_truth

    resolve_box_convention(scoring.get("ap_convention", "devkit"), box_convention)  # fail before reading
    jobs = folder_jobs(models_index, pred_dir, out_dir)
    truth = load_ground_truth(gt)
    if scoring.get("bootstrap", DEFAULT_RESAMPLES):
        # A test set that cannot be redrawn as asked is the ground truth's fault, not a model's.
        bootstrap_groups(truth, scoring.get("bootstrap_unit", "image"))
    results = {}
    for name, meta, pred, out in jobs:
        try:
            metrics = evaluate(truth, pred, box_convention=box_convention, meta=meta, coco=coco,
                               progress=progress, **scoring)
        except ValueError as exc:
            raise ValueError(f"model {name}: {exc}") from None
        write_json(out, metrics)
        log.info("%s: mAP50 segm %.2f -> %s", name, metrics["mAP50_segm"], out)
        results[name] = metrics
    return results
