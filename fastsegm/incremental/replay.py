"""Replaying a target data set object by object (docs/incremental.md#the-replay).

`stream_steps` cuts a training split into the sequences a robot would be shown: the classes in
order of first appearance, each image in the step of the last of its classes to appear, so that
no image shows an object the learner has not been taught yet (HO-3D, one object per image:
one step per object, its sequences together; YCB-Video-like scenes: an image waits for its last
object, and classes whose images all wait are taught together with the next one).
`replay_incremental` teaches the steps one after another and, after each, scores the model on
the test images that show a class seen so far, with the ground truth of the seen classes only
(an object not taught yet is background: calling it a known class is a false positive, the
problem of Fig. 10). One row per step goes to OUT/incremental.csv, and one per update after the
first to OUT/false_positives.csv: the old classes' false positives on the new object's test images
before and after the update, with and without retraining them (`fastsegm.incremental.false_positives`).
"""

from __future__ import annotations

import dataclasses
import logging
import os
import shutil
from pathlib import Path
from typing import Any, Mapping, Sequence

from fastsegm.incremental.csv_files import class_list, read_rows, write_rows
from fastsegm.incremental.false_positives import CSV_NAME as FP_CSV_NAME, write_false_positive_csv
from fastsegm.incremental.views import SeenClassView, SequenceView

log = logging.getLogger(__name__)

#: The four headline metrics (fastsegm.evaluation.METRIC_KEYS), repeated to keep this import-light.
METRICS = ("mAP50_bbox", "mAP50_segm", "mAP70_bbox", "mAP70_segm")
#: Columns of incremental.csv. classes: every class seen after the step (";"-separated);
#: new_classes: those the step added; update_s: the update's Train Time (every timed phase);
#: after_acquisition_s: without the extraction.
INCREMENTAL_COLUMNS = ("run", "dataset", "trial", "seed", "n_B", "step", "classes", "new_classes",
                       "num_classes", "images_seen", "sequence_images", "quota", "test_images",
                       *METRICS, "update_s", "after_acquisition_s")
CSV_NAME = "incremental.csv"
FINAL_MODEL_NAME = "model_incremental.pt"
TIMING_NAME = "timing.csv"


@dataclasses.dataclass(frozen=True)
class ReplayStep:
    """One sequence of the replay: the classes it teaches and its images (indices in the split)."""

    classes: tuple[int, ...]
    indices: tuple[int, ...]

    @property
    def name(self) -> str:
        return "classes " + ";".join(map(str, self.classes))


def stream_steps(labels: Sequence[Sequence[int]]) -> list[ReplayStep]:
    """The replay's steps from each training image's labels (in split order).

    Classes are ordered by first appearance; an image goes to the step of its latest class in
    that order; a class none of whose images is in its own step joins the next step.
    Raises ValueError for an image without labels (the training readers drop those).
    """
    order: dict[int, int] = {}
    for position, image_labels in enumerate(labels):
        if len(image_labels) == 0:
            raise ValueError(f"training image {position} has no object: it cannot be part of a sequence")
        for label in sorted(int(c) for c in image_labels):
            order.setdefault(label, len(order))
    by_step: dict[int, list[int]] = {}
    for position, image_labels in enumerate(labels):
        by_step.setdefault(max(order[int(c)] for c in image_labels), []).append(position)
    classes_in_order = sorted(order, key=order.get)
    steps, taught = [], 0
    for last in sorted(by_step):
        steps.append(ReplayStep(tuple(classes_in_order[taught:last + 1]), tuple(by_step[last])))
        taught = last + 1
    return steps


def image_labels(dataset: Any, progress: bool = False) -> list[list[int]]:
    """Each image's class ids (one pass over the dataset)."""
    from fastsegm.progress import tqdm

    return [sorted({int(c) for c in dataset[i].labels})
            for i in tqdm(range(len(dataset)), desc="labels", unit="img", disable=not progress, leave=False)]


def evaluate_seen(modules: Any, network: tuple[Any, Any], test: SeenClassView, device: Any,
                  progress: bool = False) -> dict[str, float]:
    """The four mAPs of `modules` on the seen-class view of the test split (untimed: evaluation
    is never part of the Train Time)."""
    from fastsegm.baselines.validation import predict_records
    from fastsegm.data.coco_writers import gt_document
    from fastsegm.evaluation import evaluate
    from fastsegm.heads import OnlinePredictor

    model, taps = network
    predictor = OnlinePredictor(model, taps, modules, use_online_rpn=True)
    records = predict_records(predictor, test, device, progress=progress, desc="predict seen classes")
    metrics = evaluate(gt_document(test, progress=False), records, coco=False, progress=False, bootstrap=0)
    return {key: metrics[key] for key in METRICS}


def write_incremental_csv(path: str | os.PathLike, rows: Sequence[Mapping[str, Any]]) -> None:
    """incremental.csv, atomically (None / NaN cells empty, class lists ";"-separated)."""
    write_rows(path, INCREMENTAL_COLUMNS, rows)


def read_incremental_csv(path: str | os.PathLike) -> list[dict[str, Any]]:
    """incremental.csv back, typed: ints for counts, floats (None when empty) for mAPs and times,
    lists of ints for classes. Raises ValueError naming the file for another header."""
    path = Path(path)
    raw = read_rows(path, INCREMENTAL_COLUMNS, "incremental CSV")
    ints = ("trial", "seed", "n_B", "step", "num_classes", "images_seen", "sequence_images", "quota",
            "test_images")
    rows = []
    for line, row in enumerate(raw, 2):
        try:
            typed: dict[str, Any] = {"run": row["run"] or None, "dataset": row["dataset"]}
            typed.update({key: int(row[key]) if row[key] != "" else None for key in ints})
            typed.update({key: float(row[key]) if row[key] != "" else None
                          for key in (*METRICS, "update_s", "after_acquisition_s")})
            typed.update({key: class_list(row[key]) for key in ("classes", "new_classes")})
        except ValueError as exc:
            raise ValueError(f"{path}, line {line}: {exc}") from None
        rows.append(typed)
    return rows


def final_gap(rows: Sequence[Mapping[str, Any]], batch_metrics: Mapping[str, Any],
              metric: str = "mAP50_segm") -> float:
    """Claim 7's quantity for one trial: the incremental model's `metric` after its last step
    minus the batch model's (trained on the same images, scored on the same test set, in
    points). rows: `read_incremental_csv` of the trial; batch_metrics: its METRICS.json dict.
    Raises ValueError when the last step was not evaluated or the metric is unknown."""
    if metric not in METRICS:
        raise ValueError(f"metric {metric!r} is not one of {list(METRICS)}")
    if not rows:
        raise ValueError("the incremental run has no step")
    last = max(rows, key=lambda r: r["step"])
    if last.get(metric) is None or batch_metrics.get(metric) is None:
        raise ValueError(f"{metric} is missing after the last incremental step or in the batch metrics")
    return float(last[metric]) - float(batch_metrics[metric])


def _step_row(context: Mapping[str, Any], record: Any, classes: Sequence[int], test_images: int,
              metrics: Mapping[str, float] | None) -> dict[str, Any]:
    return {**context, "step": record.step, "classes": list(classes), "new_classes": record.new_classes,
            "num_classes": len(classes), "images_seen": record.images_seen,
            "sequence_images": record.sequence_images, "quota": record.quota, "test_images": test_images,
            **{key: (metrics or {}).get(key) for key in METRICS}, "update_s": record.update_s,
            "after_acquisition_s": record.after_acquisition_s}


def _open_learner(state_dir: Path, settings: Any, pretrained: Mapping[str, Any], steps: list[ReplayStep]) -> Any:
    """The learner to continue: the saved one when the state holds a prefix of this replay, else a
    new one. Raises ValueError when the saved state was taught with other settings or steps."""
    from fastsegm.incremental.learner import IncrementalLearner
    from fastsegm.incremental.state_file import has_state, load_state, state_path

    if not has_state(state_dir):
        return IncrementalLearner(settings, state_dir, pretrained)
    learner = load_state(state_dir)
    if learner.settings.to_dict() != settings.to_dict():
        raise ValueError(f"{state_path(state_dir)}: the state was taught with other settings; use another "
                         "--state folder (or delete it) to replay with these")
    done = [(r.sequence, r.sequence_images) for r in learner.history]
    wanted = [(s.name, len(s.indices)) for s in steps[:len(done)]]
    if done != wanted:
        raise ValueError(f"{state_path(state_dir)}: the state was taught the sequences {done}, this replay's "
                         f"first ones are {wanted}; use another --state folder")
    return learner


def replay_incremental(pretrained_path: str | os.PathLike, dataset: str, root: str | os.PathLike,
                       train_split: str | os.PathLike, test_split: str | os.PathLike, config: Any,
                       seed: int, out_dir: str | os.PathLike, *, n_B: int | None = None, trial: int = 0,
                       run: str | None = None, state_dir: str | os.PathLike | None = None,
                       max_steps: int | None = None, device: Any = None, progress: bool = True,
                       method: str = "ours_incremental", variant: str | None = None,
                       head: str | None = None) -> list[dict[str, Any]]:
    """Teach `train_split` step by step (`stream_steps`), scoring each step on the seen classes of
    `test_split`; returns the CSV rows.

    config: method config (as `fastsegm train`; protocol Ours' settings of `dataset` are used).
    n_B: the Minibootstrap batches (default: the config's benchmark_n_B). state_dir: the
    learner's state (default OUT/state); a state holding the first steps of this replay is
    continued, so a crashed run resumes. max_steps: stop after that many steps (None: all).
    method / variant / head: the run's identity in the model's meta and its timing rows (the
    workflow runs the replay as variant "incremental" of its Ours method).
    Writes OUT/incremental.csv and OUT/false_positives.csv after every step and, at the end, OUT/model_incremental.pt (a
    "kernel_heads" file for `fastsegm predict`) with OUT/models.json and OUT/timing.csv (each
    phase summed over the updates: the Train Time of teaching every object).
    Raises FileNotFoundError / ValueError naming the bad file or setting.
    """
    import torch

    from fastsegm.data import load_manifest, open_split
    from fastsegm.heads.serialization import MODEL_KIND
    from fastsegm.incremental.learner import IncrementalSettings
    from fastsegm.incremental.state_file import heads_file
    from fastsegm.model_index import model_entry, write_models_index
    from fastsegm.models import load_pretrained
    from fastsegm.protocols.method_config import load_method_config, resolve_protocol_config
    from fastsegm.protocols.train import sha256_file
    from fastsegm.provenance import RunMeta
    from fastsegm.timing import write_timing_csv

    manifest = load_manifest(dataset)
    for path, what in ((pretrained_path, "pre-trained model file"), (train_split, "training split file"),
                       (test_split, "test split file")):
        if not Path(path).is_file():
            raise FileNotFoundError(f"{what} {path} does not exist")
    protocol_settings = resolve_protocol_config(load_method_config(config), manifest.name, "ours")
    n_B = int(n_B or protocol_settings["benchmark_n_B"])
    heads = dict(protocol_settings["heads"], seed=int(seed))
    from fastsegm.heads.config import resolve_config

    settings = IncrementalSettings(n_B=n_B, BS=int(protocol_settings["BS"]), seed=int(seed),
                                   heads=resolve_config(heads), extraction=protocol_settings["extraction"])
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    state_dir = Path(state_dir) if state_dir is not None else out_dir / "state"
    device = torch.device(device) if device is not None else torch.device(
        "cuda" if torch.cuda.is_available() else "cpu")
    model, taps, metadata = load_pretrained(pretrained_path)
    model.to(device)
    pretrained = {"path": str(pretrained_path), "sha256": sha256_file(pretrained_path),
                  "preset": metadata.get("preset")}
    train = open_split(manifest, root, train_split, train=True, progress=progress)
    test = open_split(manifest, root, test_split, train=False, progress=progress)
    steps = stream_steps(image_labels(train, progress))
    test_labels = image_labels(test, progress)
    learner = _open_learner(state_dir, settings, pretrained, steps)
    context = {"run": run, "dataset": manifest.name, "trial": trial, "seed": seed, "n_B": n_B}
    csv_path = out_dir / CSV_NAME
    rows = _rows_done(csv_path, learner.steps_done)
    fp_path = out_dir / FP_CSV_NAME
    fp_rows = _false_positive_rows_done(fp_path, learner.steps_done)
    last = len(steps) if max_steps is None else min(len(steps), int(max_steps))
    for position in range(len(rows), last):
        before = None
        if position >= learner.steps_done:
            step = steps[position]
            before = learner.modules
            learner.learn(model, taps, SequenceView(train, step.indices), name=step.name, device=device,
                          progress=progress)
        record = learner.history[position]
        seen = sorted({c for s in steps[:position + 1] for c in s.classes})
        view = SeenClassView(test, test_labels, seen)
        if position == learner.steps_done - 1:
            metrics = evaluate_seen(learner.modules, (model, taps), view, device, progress) if len(view) else None
        else:  # an older step whose row was lost: its model is gone, only its update is known
            log.warning("incremental step %d: no row in %s and its model is gone; written unscored", position,
                        csv_path)
            metrics = None
        if position > 0 and (before is not None or all(r["step"] != position for r in fp_rows)):
            # Counted when this process taught the step (a resumed step keeps the row it has).
            fp_rows = [r for r in fp_rows if r["step"] != position]
            fp_rows.append(_false_positive_row(context, position, steps, test, test_labels, before,
                                               learner.modules, (model, taps), device))
            write_false_positive_csv(fp_path, fp_rows)
        rows.append(_step_row(context, record, seen, len(view), metrics))
        write_incremental_csv(csv_path, rows)
        log.info("incremental step %d (%s): %s", position, steps[position].name,
                 ", ".join(f"{k} {v:.1f}" for k, v in (metrics or {}).items()))
    if learner.steps_done:
        final = out_dir / FINAL_MODEL_NAME
        shutil.copyfile(heads_file(state_dir), final)
        meta = RunMeta(run=run, dataset=manifest.name, method=method, head=head, variant=variant,
                       trial=trial, seed=seed, n_B=n_B, shuffle=True)
        write_timing_csv(out_dir / TIMING_NAME, update_timing_rows(meta, learner.history, str(device)))
        write_models_index(out_dir, [model_entry(out_dir, final, MODEL_KIND, meta)])
    return rows


def _false_positive_row(context: Mapping[str, Any], position: int, steps: Sequence[ReplayStep], test: Any,
                        test_labels: Sequence[Sequence[int]], before: Any, after: Any, network: tuple[Any, Any],
                        device: Any) -> dict[str, Any]:
    """The false-positive counts of update `position` (fastsegm.incremental.false_positives);
    empty counts when the model before it is gone (a resumed run) or no test image shows its classes."""
    from fastsegm.incremental.false_positives import IOU_THRESHOLD, SCORE_THRESHOLD, false_positive_counts

    new = list(steps[position].classes)
    old = sorted({c for s in steps[:position] for c in s.classes})
    view = SeenClassView(test, test_labels, seen=old + new, shown=new)
    row = {**context, "step": position, "new_classes": new, "old_classes": old, "images": len(view),
           "objects": None, "score_threshold": SCORE_THRESHOLD, "iou_threshold": IOU_THRESHOLD}
    if before is None or not len(view):
        return row
    return {**row, **false_positive_counts(network, before, after, view, old, device)}


def _false_positive_rows_done(path: Path, steps_done: int) -> list[dict[str, Any]]:
    from fastsegm.incremental.false_positives import read_false_positive_csv

    if not path.is_file():
        return []
    return [row for row in read_false_positive_csv(path) if row["step"] is not None and row["step"] < steps_done]


def update_timing_rows(meta: Any, history: Sequence[Any], device: str | None = None) -> list[dict[str, Any]]:
    """Timing rows of the final incremental model: per phase, its seconds summed over every
    update (StepRecords), in PHASES order."""
    from fastsegm.timing import PHASES, timing_row

    totals: dict[str, float] = {}
    for record in history:
        for phase, seconds in record.phases.items():
            totals[phase] = totals.get(phase, 0.0) + float(seconds)
    images = sum(int(record.sequence_images) for record in history)
    return [timing_row(meta, phase, totals[phase], images if phase == "extraction" else None, device)
            for phase in PHASES if phase in totals]


def _rows_done(csv_path: Path, steps_done: int) -> list[dict[str, Any]]:
    """The rows of an earlier run of the same replay, as far as its state got (a row beyond the
    state's steps belongs to an update that was not saved: it is dropped and redone)."""
    if not csv_path.is_file():
        return []
    rows = read_incremental_csv(csv_path)
    return [{**row} for row in rows if row["step"] is not None and row["step"] < steps_done]
