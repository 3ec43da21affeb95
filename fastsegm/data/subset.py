"""Some images of a split, still shaped like a SplitDataset (`manifest`, `split_file`), so that
`gt_document` and `predict_records` read it as they read the split itself."""

from __future__ import annotations

from typing import Any, Sequence


class SplitSubset:
    """The images `indices` (positions in `dataset`) of a split, in that order."""

    def __init__(self, dataset: Any, indices: Sequence[int]) -> None:
        self.dataset = dataset
        self.indices = [int(i) for i in indices]
        self.manifest = getattr(dataset, "manifest", None)
        self.split_file = getattr(dataset, "split_file", None)

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, index: int) -> Any:
        return self.dataset[self.indices[index]]


def evenly_spaced(dataset: Any, count: int | None) -> Any:
    """`count` images evenly spaced over `dataset` (every scene or sequence of a split in order
    keeps its share), or `dataset` itself when count is None or not smaller than it."""
    if count is None or count >= len(dataset):
        return dataset
    if count < 1:
        raise ValueError(f"an image subset needs at least one image, got {count}")
    step = len(dataset) / count
    return SplitSubset(dataset, [int(i * step) for i in range(count)])
