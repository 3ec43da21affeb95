"""Views of a split for the incremental replay: one sequence of it, and the test images of some
classes with only the annotations of the classes taught so far."""

from __future__ import annotations

import dataclasses
from typing import Any, Sequence


class SequenceView:
    """The images `indices` of a dataset, as one sequence (indexable `Sample`s) with their split
    lines (`file_names`, read without decoding the images when the dataset is a SplitDataset)."""

    def __init__(self, dataset: Any, indices: Sequence[int]) -> None:
        self.dataset = dataset
        self.indices = list(indices)
        ids, lines = getattr(dataset, "image_ids", None), getattr(dataset, "lines", None)
        self.file_names = None if ids is None or lines is None else [lines[ids[i] - 1] for i in self.indices]

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, index: int) -> Any:
        return self.dataset[self.indices[index]]


class SeenClassView:
    """Test images showing a class of `shown` (default: the seen classes), with the annotations of
    the `seen` classes only (an object not taught yet is background); shaped like a SplitDataset
    for `gt_document` (manifest, split_file) and `predict_records`."""

    def __init__(self, dataset: Any, labels: Sequence[Sequence[int]], seen: Sequence[int],
                 shown: Sequence[int] | None = None) -> None:
        self.dataset = dataset
        self.seen = {int(c) for c in seen}
        self.shown = self.seen if shown is None else {int(c) for c in shown}
        self.indices = [i for i, image_labels in enumerate(labels) if self.shown & {int(c) for c in image_labels}]
        self.manifest = getattr(dataset, "manifest", None)
        self.split_file = getattr(dataset, "split_file", None)

    def __len__(self) -> int:
        return len(self.indices)

    def sequence_of(self, image_id: int) -> str | None:
        """The video of split line `image_id`, as the dataset's (None where it has none)."""
        sequence_of = getattr(self.dataset, "sequence_of", None)
        return None if sequence_of is None else sequence_of(image_id)

    def __getitem__(self, index: int) -> Any:
        sample = self.dataset[self.indices[index]]
        keep = [k for k, label in enumerate(sample.labels) if int(label) in self.seen]
        return dataclasses.replace(sample, boxes=sample.boxes[keep], labels=sample.labels[keep],
                                   masks=sample.masks[keep])
