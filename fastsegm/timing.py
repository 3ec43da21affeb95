"""Phase timers and tidy timing rows.

A `PhaseTimer` measures named phases (extraction, rpn, detection, segmentation, finetune, ...)
with `time.perf_counter`, synchronising CUDA before each clock read so GPU work is counted where
it happens. Rows follow the timing CSV contract of docs/workflow.md:
run, dataset, method, head, variant, trial, seed, n_B, budget_s, shuffle, phase, seconds, n_images,
device. Files written before the `head` column existed are still read (their head is empty).
Evaluation is never timed: keep it outside every `phase` block.
"""

from __future__ import annotations

import contextlib
import csv
import os
import time
from pathlib import Path
from typing import Any, Iterable, Iterator

from fastsegm.atomic import atomic_open
from fastsegm.provenance import RunMeta

TIMING_COLUMNS = RunMeta.FIELDS + ("phase", "seconds", "n_images", "device")
#: Columns added since the first timing CSVs: a header lacking only these is read, the cells empty.
ADDED_COLUMNS = ("head",)


def _synchronize(device: Any) -> None:
    if device is None:
        return
    import torch

    dev = torch.device(device)
    if dev.type == "cuda" and torch.cuda.is_available():
        torch.cuda.synchronize(dev)


class PhaseTimer:
    """Accumulates wall time per phase.

    >>> timer = PhaseTimer()
    >>> with timer.phase("rpn"):
    ...     pass
    >>> timer.seconds["rpn"] >= 0
    True

    A phase entered twice accumulates. `device` (a torch device or string) is synchronised at
    both ends of every phase when it is a CUDA device.
    """

    def __init__(self, device: Any = None) -> None:
        self.device = device
        self.seconds: dict[str, float] = {}
        self.n_images: dict[str, int | None] = {}

    @contextlib.contextmanager
    def phase(self, name: str, n_images: int | None = None) -> Iterator[None]:
        _synchronize(self.device)
        start = time.perf_counter()
        try:
            yield
        finally:
            _synchronize(self.device)
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - start
            if n_images is not None:
                self.n_images[name] = n_images

    def add(self, name: str, seconds: float, n_images: int | None = None) -> None:
        """Record a phase measured elsewhere (e.g. read back from an extraction's manifest)."""
        self.seconds[name] = self.seconds.get(name, 0.0) + float(seconds)
        if n_images is not None:
            self.n_images[name] = n_images

    def total(self, phases: Iterable[str] | None = None) -> float:
        """Sum of the given phases (all by default)."""
        names = self.seconds if phases is None else phases
        return sum(self.seconds.get(name, 0.0) for name in names)

    def rows(self, meta: RunMeta, device: str | None = None) -> list[dict[str, Any]]:
        """One tidy row per phase, in the order the phases were first entered."""
        return [timing_row(meta, name, secs, self.n_images.get(name), device)
                for name, secs in self.seconds.items()]


def timing_row(meta: RunMeta, phase: str, seconds: float, n_images: int | None = None,
               device: str | None = None) -> dict[str, Any]:
    """A row of the timing CSV."""
    row = meta.to_dict()
    row.update(phase=phase, seconds=float(seconds), n_images=n_images, device=device)
    return row


def write_timing_csv(path: str | os.PathLike, rows: Iterable[dict[str, Any]]) -> None:
    """Write timing rows atomically with the contract's columns (None becomes an empty cell)."""
    with atomic_open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=TIMING_COLUMNS, extrasaction="raise")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in TIMING_COLUMNS})


def read_timing_csv(path: str | os.PathLike) -> list[dict[str, str]]:
    """Read a timing CSV back: one dict per row, keyed by every TIMING_COLUMNS name.

    A header must be exactly TIMING_COLUMNS, or TIMING_COLUMNS less ADDED_COLUMNS (an older file:
    those cells come back empty, i.e. null). Raises ValueError naming the file otherwise.
    """
    path = Path(path)
    legacy = tuple(c for c in TIMING_COLUMNS if c not in ADDED_COLUMNS)
    with open(path, newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        header = tuple(reader.fieldnames or ())
        if header == TIMING_COLUMNS:
            return list(reader)
        if header == legacy:
            return [{k: row.get(k, "") for k in TIMING_COLUMNS} for row in reader]
        raise ValueError(f"{path}: timing CSV header {list(header)} != {list(TIMING_COLUMNS)}")
