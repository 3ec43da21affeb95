"""The false-positive experiment of Sec. VIII (Fig. 10): what the old classes' detectors call a new
object before and after it is taught, with and without retraining them (docs/incremental.md#false-positives).

When object t arrives, the learner retrains the detectors of the classes it already knows with the
negatives of the new images. The paper credits that retraining with removing the false positives
on new objects. After each update `replay_incremental` predicts the test images that show a class
of that update with three models on one shared trunk:
- before: the model of the previous update (the new object is unknown to it);
- after: the updated model (old detectors retrained, Alg. 3);
- after_no_retrain: the updated model with the old classes' detectors (classifiers and box
  regressors) put back as they were before the update (`without_old_retraining`); the On-line
  RPN and the new classes' detectors are the update's. This is the ablation: teaching the new
  class without the old ones seeing its negatives.
It counts, per model, among the detections whose raw score is above `score_threshold` (0: the
classifiers' decision boundary, labels being +-1):
- fp: the old classes' detections that match no ground-truth object of their class (IoU >=
  `iou_threshold`, each object matched once, highest score first);
- mislabelled: the new objects whose best detection (the highest score among those overlapping
  the object at IoU >= `iou_threshold`) is of an old class: the object the robot would name
  wrongly (Fig. 10's glass called a masterchef).
Per-class NMS keeps an old class's box and the new class's box on the same object, so retraining
shows in both: fewer old-class boxes above the boundary, and the new class outscoring them.
One row per update after the first goes to OUT/false_positives.csv.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

from fastsegm.incremental.csv_files import class_list, read_rows, write_rows

#: The models compared, in the order they are predicted.
MODELS = ("before", "after", "after_no_retrain")
#: The counts per model: false positives of old classes, new objects named as an old class.
COUNTS = tuple(f"{what}_{model}" for what in ("fp", "mislabelled") for model in MODELS)
#: Columns of false_positives.csv. old_classes / new_classes: ";"-separated class ids; images: the
#: test images showing a new class; objects: the new classes' objects on them; then COUNTS.
FALSE_POSITIVE_COLUMNS = ("run", "dataset", "trial", "seed", "n_B", "step", "new_classes", "old_classes",
                          "images", "objects", "score_threshold", "iou_threshold", *COUNTS)
CSV_NAME = "false_positives.csv"
#: A detection counts when its raw score is above this (the decision boundary of +-1 labels).
SCORE_THRESHOLD = 0.0
#: A detection of an old class is true when it overlaps an object of that class this much.
IOU_THRESHOLD = 0.5


class Renormalized:
    """A head fitted on features normalised by `target`, used where features arrive normalised by
    `source`: predict(x) = estimator.predict(target(source^-1(x))). So a detector kept from an
    earlier update scores exactly as it did, inside a module whose normaliser has been refitted.
    Saves and moves like an estimator (state_dict / from_state of its three parts)."""

    PARTS = ("estimator", "source", "target")

    def __init__(self, estimator: Any, source: Any, target: Any) -> None:
        self.estimator, self.source, self.target = estimator, source, target

    def get_params(self) -> dict[str, Any]:
        return {part: getattr(self, part) for part in self.PARTS}

    def state_dict(self) -> dict[str, Any]:
        return {f"{part}.{name}": value for part in self.PARTS
                for name, value in getattr(self, part).state_dict().items()}

    @classmethod
    def from_state(cls, params: Mapping[str, Any], state: Mapping[str, Any]) -> "Renormalized":
        from fastsegm.heads.modules import init_params

        rebuilt = {}
        for part in cls.PARTS:
            prefix = f"{part}."
            own = {name[len(prefix):]: value for name, value in state.items() if name.startswith(prefix)}
            rebuilt[part] = type(params[part]).from_state(init_params(params[part]), own)
        return cls(**rebuilt)

    def predict(self, X: Any) -> Any:
        return self.estimator.predict(self.target.transform(self.source.inverse_transform(X)))


def without_old_retraining(after: Any, before: Any) -> Any:
    """`after` (OnlineModules of an update) with the detection classifiers and box regressors of
    every class `before` had put back as `before` had them (through `Renormalized` where the two
    normalisers differ). RPN, segmentation and the new classes' detectors stay `after`'s."""
    new, old = after.detection, before.detection
    classifiers = dict(new.classifiers)
    classifiers.update({c: Renormalized(head, new.normalizer, old.normalizer) for c, head in old.classifiers.items()})
    regressors = dict(new.regressors)
    regressors.update({c: Renormalized(r, new.normalizer, old.normalizer) if new.regress_on_normalized else r
                       for c, r in old.regressors.items()})
    detection = dataclasses.replace(new, classifiers=classifiers, regressors=regressors,
                                    keys=sorted(set(new.keys) | set(old.keys)))
    return dataclasses.replace(after, detection=detection)


def count_false_positives(outputs: Sequence[Mapping[str, Any]], samples: Sequence[Any], classes: Sequence[int],
                          score_threshold: float = SCORE_THRESHOLD, iou_threshold: float = IOU_THRESHOLD) -> int:
    """Detections of `classes` above `score_threshold` that match no object of their class.

    outputs: per image, a prediction dict (boxes (N, 4) xyxy, scores (N,), labels (N,)); samples:
    the images' `Sample`s (boxes xyxy, labels). Within an image and class, detections are matched
    in descending score to the objects of that class not yet matched, at IoU >= iou_threshold.
    """
    import torch
    from torchvision.ops import box_iou

    counted = {int(c) for c in classes}
    false = 0
    for output, sample in zip(outputs, samples, strict=True):
        scores, labels = output["scores"].cpu(), output["labels"].cpu()
        boxes = output["boxes"].cpu().to(torch.float32)
        truth_boxes = torch.as_tensor(sample.boxes, dtype=torch.float32).reshape(-1, 4)
        truth_labels = torch.as_tensor(sample.labels).reshape(-1)
        for label in counted & {int(c) for c in labels.tolist()}:
            chosen = torch.where((labels == label) & (scores > score_threshold))[0]
            chosen = chosen[torch.argsort(scores[chosen], descending=True)]
            objects = truth_boxes[truth_labels == label]
            free = torch.ones(len(objects), dtype=torch.bool)
            overlaps = box_iou(boxes[chosen], objects) if len(objects) else None
            for row in range(len(chosen)):
                if overlaps is not None:
                    candidates = torch.where(free & (overlaps[row] >= iou_threshold))[0]
                    if len(candidates):
                        free[candidates[torch.argmax(overlaps[row, candidates])]] = False
                        continue
                false += 1
    return false


def count_mislabelled(outputs: Sequence[Mapping[str, Any]], samples: Sequence[Any], new_classes: Sequence[int],
                      old_classes: Sequence[int], score_threshold: float = SCORE_THRESHOLD,
                      iou_threshold: float = IOU_THRESHOLD) -> int:
    """The objects of `new_classes` whose best detection above `score_threshold` overlapping them
    at IoU >= iou_threshold is of one of `old_classes` (an object no detection overlaps is not
    counted: missed, not mislabelled)."""
    import torch
    from torchvision.ops import box_iou

    new, old = {int(c) for c in new_classes}, {int(c) for c in old_classes}
    wrong = 0
    for output, sample in zip(outputs, samples, strict=True):
        keep = output["scores"].cpu() > score_threshold
        scores, labels = output["scores"].cpu()[keep], output["labels"].cpu()[keep]
        boxes = output["boxes"].cpu().to(torch.float32)[keep]
        truth_labels = torch.as_tensor(sample.labels).reshape(-1)
        objects = torch.as_tensor(sample.boxes, dtype=torch.float32).reshape(-1, 4)[
            torch.tensor([int(c) in new for c in truth_labels.tolist()], dtype=torch.bool)]
        if not len(objects) or not len(boxes):
            continue
        overlaps = box_iou(objects, boxes) >= iou_threshold
        for row in overlaps:
            if row.any():
                best = torch.where(row)[0][torch.argmax(scores[row])]
                wrong += int(labels[best]) in old
    return wrong


def false_positive_counts(network: tuple[Any, Any], before: Any, after: Any, view: Any,
                          old_classes: Sequence[int], device: Any, score_threshold: float = SCORE_THRESHOLD,
                          iou_threshold: float = IOU_THRESHOLD) -> dict[str, int]:
    """COUNTS on `view` (a `SeenClassView` of the test images showing the new classes, `shown`,
    annotated with every class seen; untimed: evaluation), with "objects": the new classes'
    objects. The three models share one trunk pass per image."""
    import torch

    from fastsegm.heads import OnlinePredictor
    from fastsegm.heads.inference import SharedTrunkPredictor

    model, taps = network
    candidates = {"before": before, "after": after, "after_no_retrain": without_old_retraining(after, before)}
    shared = SharedTrunkPredictor([OnlinePredictor(model, taps, candidates[name], use_online_rpn=True)
                                   for name in MODELS])
    counts = dict.fromkeys(COUNTS, 0)
    objects = 0
    with torch.inference_mode():
        for index in range(len(view)):
            sample = view[index]
            objects += sum(int(c) in view.shown for c in sample.labels)
            image = sample.to_torchvision()[0].to(device)
            for name, outputs in zip(MODELS, shared.predict([image])):
                counts[f"fp_{name}"] += count_false_positives(outputs, [sample], old_classes, score_threshold,
                                                              iou_threshold)
                counts[f"mislabelled_{name}"] += count_mislabelled(outputs, [sample], view.shown, old_classes,
                                                                   score_threshold, iou_threshold)
    return {"objects": objects, **counts}


def write_false_positive_csv(path: str | os.PathLike, rows: Sequence[Mapping[str, Any]]) -> None:
    """false_positives.csv, atomically (empty cells for counts that could not be made)."""
    write_rows(path, FALSE_POSITIVE_COLUMNS, rows)


def read_false_positive_csv(path: str | os.PathLike) -> list[dict[str, Any]]:
    """false_positives.csv back, typed (ints; None for an empty count; class lists). Raises
    ValueError naming the file (and line) for another header or a bad cell."""
    path = Path(path)
    raw = read_rows(path, FALSE_POSITIVE_COLUMNS, "false-positive CSV")
    rows = []
    for line, row in enumerate(raw, 2):
        try:
            typed: dict[str, Any] = {"run": row["run"] or None, "dataset": row["dataset"]}
            typed.update({key: int(row[key]) if row[key] != "" else None
                          for key in ("trial", "seed", "n_B", "step", "images", "objects", *COUNTS)})
            typed.update({key: float(row[key]) for key in ("score_threshold", "iou_threshold")})
            typed.update({key: class_list(row[key]) for key in ("new_classes", "old_classes")})
        except ValueError as exc:
            raise ValueError(f"{path}, line {line}: {exc}") from None
        if any(typed[key] is not None and typed[key] < 0 for key in ("images", "objects", *COUNTS)):
            raise ValueError(f"{path}, line {line}: a negative count")
        rows.append(typed)
    return rows
