"""One record per measured run: a metrics file joined with its timing rows.

Join rule (the only one: `fastsegm tabulate` and the report both call `join_runs`): a timing row
belongs to a metrics file when run, dataset, method, variant and trial are equal, and each of head,
seed, n_B, budget_s, shuffle is equal or empty in the row. An empty field marks a phase shared by
several runs of a trial, e.g. the one extraction that serves the whole n_B sweep. Per phase the
most specific row wins, so a run-wide row never adds to a per-budget one.

Train Time = sum of a run's phases (every one in fastsegm.timing.PHASES, the list the writers use);
time after acquisition = the sum without the phases absorbed in data acquisition
(fastsegm.timing.ACQUISITION_PHASES: `extraction`, `store_features`), the stream setting of Sec. VII.
A phase whose row records its CPU time and threads is checked for load (`fastsegm.timing.is_loaded`);
a row without them (an older file) is not.
"""

from __future__ import annotations

import dataclasses
from collections import defaultdict
from typing import Any, Iterable

from fastsegm.reporting.collect import METRIC_KEYS
from fastsegm.reporting.scoring import EXTRA_KEYS
from fastsegm.timing import after_acquisition_time, is_loaded, train_time, utilisation

IDENTITY_FIELDS = ("run", "dataset", "method", "variant", "trial")
SHARED_FIELDS = ("head", "seed", "n_B", "budget_s", "shuffle")


@dataclasses.dataclass
class Run:
    """A metrics file and its timings.

    meta: the RunMeta fields; metrics: the four mAPs (percent) and the optional numbers of
    `fastsegm.reporting.scoring.EXTRA_KEYS` (None where the file has none); phases: seconds per
    phase; phase_images: images per phase where the timer recorded them; phase_cpu /
    phase_threads / phase_device: each phase's process CPU seconds, torch threads and device
    (None where the row has none); train_time_s and after_acquisition_s are None when no timing
    row matched.
    """

    meta: dict[str, Any]
    metrics: dict[str, float]
    path: str
    phases: dict[str, float]
    phase_images: dict[str, int]
    phase_cpu: dict[str, float | None] = dataclasses.field(default_factory=dict)
    phase_threads: dict[str, int | None] = dataclasses.field(default_factory=dict)
    phase_device: dict[str, str | None] = dataclasses.field(default_factory=dict)

    @property
    def train_time_s(self) -> float | None:
        return train_time(self.phases) if self.phases else None

    @property
    def after_acquisition_s(self) -> float | None:
        return after_acquisition_time(self.phases) if self.phases else None

    def utilisation(self, phase: str) -> float | None:
        """CPU / (wall x threads) of `phase`; None where the row lacks CPU time or threads."""
        return utilisation(self.phases.get(phase), self.phase_cpu.get(phase), self.phase_threads.get(phase))

    def loaded(self, phase: str) -> bool | None:
        """Whether `phase` ran on a loaded machine (fastsegm.timing.is_loaded); None: not checked."""
        return is_loaded(self.phases.get(phase), self.phase_cpu.get(phase), self.phase_threads.get(phase),
                         self.phase_device.get(phase))

    @property
    def loaded_phases(self) -> tuple[str, ...]:
        """The phases flagged as loaded, in the order the run has them."""
        return tuple(phase for phase in self.phases if self.loaded(phase))

    def value(self, key: str) -> float | None:
        """A metric, `train_time_s` or `after_acquisition_s`."""
        if key in self.metrics:
            return self.metrics[key]
        if key in ("train_time_s", "after_acquisition_s"):
            return getattr(self, key)
        raise KeyError(f"unknown value {key!r}")


def _meta_key(meta: dict[str, Any], fields: Iterable[str]) -> tuple:
    return tuple(meta[f] for f in fields)


def check_unique_timing_rows(rows: list[dict[str, Any]]) -> None:
    """Raise ValueError when two timing rows have the same meta and phase (they would count twice)."""
    seen: dict[tuple, dict[str, Any]] = {}
    for row in rows:
        key = _meta_key(row, IDENTITY_FIELDS + SHARED_FIELDS) + (row["phase"],)
        if key in seen:
            first = seen[key]
            raise ValueError(f"timing row {row['path']}:{row['line']} repeats phase {row['phase']!r} of "
                             f"{first['path']}:{first['line']} for the same run; remove one of them")
        seen[key] = row


def _specificity(row: dict[str, Any], meta: dict[str, Any]) -> int | None:
    """How many shared fields the row matches exactly; None if one of them contradicts the run."""
    score = 0
    for field in SHARED_FIELDS:
        if row[field] is None:
            continue
        if row[field] != meta[field]:
            return None
        score += 1
    return score


def join_runs(metrics: list[dict[str, Any]], timings: list[dict[str, Any]]) -> list[Run]:
    """Join metrics records (collect.load_metrics_file) with timing rows (collect.load_timing_file).

    Returns one Run per metrics record, in input order. Raises ValueError when two metrics files
    have the same meta, when timing rows repeat, or when two equally specific rows give one phase.
    """
    by_meta: dict[tuple, str] = {}
    for record in metrics:
        key = _meta_key(record["meta"], IDENTITY_FIELDS + SHARED_FIELDS)
        if key in by_meta:
            raise ValueError(f"metrics files {by_meta[key]} and {record['path']} have the same meta "
                             f"{record['meta']}; each run must be scored once")
        by_meta[key] = record["path"]
    check_unique_timing_rows(timings)
    candidates: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for row in timings:
        candidates[_meta_key(row, IDENTITY_FIELDS)].append(row)

    runs = []
    for record in metrics:
        meta = record["meta"]
        best: dict[str, tuple[int, dict[str, Any]]] = {}
        for row in candidates.get(_meta_key(meta, IDENTITY_FIELDS), []):
            score = _specificity(row, meta)
            if score is None:
                continue
            held = best.get(row["phase"])
            if held is not None and held[0] == score:
                raise ValueError(f"{record['path']}: phase {row['phase']!r} is given by two timing rows "
                                 f"equally specific for this run: {held[1]['path']}:{held[1]['line']} "
                                 f"and {row['path']}:{row['line']}")
            if held is None or score > held[0]:
                best[row["phase"]] = (score, row)
        phases = {phase: row["seconds"] for phase, (_, row) in best.items()}
        images = {phase: row["n_images"] for phase, (_, row) in best.items() if row["n_images"]}
        values = {k: record[k] for k in METRIC_KEYS} | {k: record.get(k) for k in EXTRA_KEYS}
        runs.append(Run(meta=dict(meta), metrics=values,
                        path=record["path"], phases=phases, phase_images=images,
                        phase_cpu={phase: row.get("cpu_seconds") for phase, (_, row) in best.items()},
                        phase_threads={phase: row.get("threads") for phase, (_, row) in best.items()},
                        phase_device={phase: row.get("device") for phase, (_, row) in best.items()}))
    return runs
