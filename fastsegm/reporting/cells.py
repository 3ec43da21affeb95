"""Mean +- std over trials for each configuration a table, figure or claim uses.

A *cell* is one configuration of one dataset summarised over its trials. Cell names:
`<method>` (the benchmark configuration), `<method>@<variant>` (e.g. `ours@no_shuffle`,
`ours@random_init`, `full@one_epoch`); a run with `shuffle = false` and no variant (or the
one-epoch snapshot of such a run) is `<method>@no_shuffle` too. A *curve* is a list of cells of one
method along its time budgets (when it has budget runs: the baselines) or its n_B sweep, for the
trade-off figures. `role_view` renames cells by the paper method they stand for, for the claims.

Std is the population std (ddof = 0). A configuration with fewer trials than expected keeps its
mean over the trials it has and says which trials are missing (`Cell.missing_trials`).

A cell never pretends to be a configuration that was not run. When the benchmark configuration of
a method is missing (no run without a time budget, or an n_B sweep without the benchmark n_B), the
nearest run fills the tables' row but is marked `Cell.stand_in` (why), and no claim is decided on
it; a baseline without a one-epoch run has no `@one_epoch` cell; a budget point without timing
rows has no time (it is not on the trade-off curve in time, and the stream claim cannot use it).
"""

from __future__ import annotations

import dataclasses
import math
from collections import defaultdict
from typing import Any, Callable, Iterable, Mapping

import numpy as np

from fastsegm.reporting.collect import METRIC_KEYS
from fastsegm.reporting.runs import Run
from fastsegm.reporting.scoring import EXTRA_KEYS

#: The values summarised over trials: the mAPs, their interval bounds and COCO cross-check (each a
#: mean over the trials that have one), and the two times.
VALUE_KEYS = METRIC_KEYS + EXTRA_KEYS + ("train_time_s", "after_acquisition_s")
#: Variant label a baseline's one-epoch (shuffled) run carries for the shuffling ablation.
ONE_EPOCH_VARIANT = "one_epoch"
NO_SHUFFLE_VARIANT = "no_shuffle"


@dataclasses.dataclass(frozen=True)
class Stat:
    """mean, population std (ddof = 0) and median of n values; mean None when n == 0; std None if
    unknown; median None when not known (the paper's numbers give a mean and a std only)."""

    mean: float | None
    std: float | None
    n: int
    median: float | None = None

    @classmethod
    def of(cls, values: Iterable[float | None]) -> "Stat":
        kept = [float(v) for v in values if v is not None and not math.isnan(v)]
        if not kept:
            return cls(None, None, 0)
        return cls(float(np.mean(kept)), float(np.std(kept, ddof=0)), len(kept), float(np.median(kept)))


@dataclasses.dataclass
class Cell:
    """One configuration of one dataset over its trials.

    values: Stat per VALUE_KEYS entry; trials: the trial indices that have a metrics file;
    n_expected: trials the run should have (None if unknown); config: the selected meta fields
    (method, variant, n_B, budget_s, shuffle); note: how it was chosen, when that needs saying;
    stand_in: why the cell holds another configuration than the one it names ("" when it holds
    its own: the claims use only those); loaded: the phases flagged as loaded in any of its runs.
    """

    name: str
    dataset: str
    values: dict[str, Stat]
    trials: tuple[int, ...]
    n_expected: int | None
    config: dict[str, Any]
    note: str = ""
    stand_in: str = ""
    loaded: tuple[str, ...] = ()

    def stat(self, key: str) -> Stat:
        return self.values.get(key, Stat(None, None, 0))

    @property
    def n(self) -> int:
        return len(self.trials)

    @property
    def missing_trials(self) -> tuple[int, ...]:
        if self.n_expected is None:
            return ()
        return tuple(t for t in range(self.n_expected) if t not in self.trials)

    def trials_label(self) -> str:
        """"3", or "2 of 3 (missing trial 2)" when trials are missing."""
        missing = self.missing_trials
        if not missing and (self.n_expected is None or self.n >= self.n_expected):
            return str(self.n)
        which = ", ".join(str(t) for t in missing)
        return f"{self.n} of {self.n_expected} (missing trial {which})"


@dataclasses.dataclass
class ResultSet:
    """Cells and curves per dataset: cells[dataset][name], curves[dataset][method] (sorted by time)."""

    cells: dict[str, dict[str, Cell]]
    curves: dict[str, dict[str, list[Cell]]]
    n_expected: int | None = None
    trials_source: str = ""

    def cell(self, dataset: str, name: str) -> Cell | None:
        return self.cells.get(dataset, {}).get(name)


def summarise(name: str, dataset: str, runs: list[Run], n_expected: int | None,
              config: Mapping[str, Any], note: str = "", stand_in: str = "") -> Cell:
    """The Cell of `runs` (the trials of one configuration)."""
    values = {key: Stat.of(run.value(key) for run in runs) for key in VALUE_KEYS}
    trials = tuple(sorted({run.meta["trial"] for run in runs}))
    loaded = tuple(dict.fromkeys(phase for run in runs for phase in run.loaded_phases))
    return Cell(name, dataset, values, trials, n_expected, dict(config), note, stand_in, loaded)


def _config_key(meta: Mapping[str, Any]) -> tuple:
    return (meta["method"], meta["variant"], meta["n_B"], meta["budget_s"], meta["shuffle"])


def cell_name(meta: Mapping[str, Any]) -> str:
    """The cell a run's configuration belongs to (see the module docstring)."""
    suffix = meta["variant"]
    if meta["shuffle"] is False and suffix in (None, ONE_EPOCH_VARIANT):
        suffix = NO_SHUFFLE_VARIANT  # the one-epoch run without shuffling is the ablation's other side
    return meta["method"] if suffix is None else f"{meta['method']}@{suffix}"


def expected_trials(provenance: list[Mapping[str, Any]], runs: list[Run],
                    override: int | None = None) -> tuple[int | None, str]:
    """How many trials each configuration should have, and where that number comes from.

    Order: `override`; else `trials` / `n_trials` (an int or a list) or `seeds` (a list) in a
    provenance record's config (top level or one level down; the largest if they disagree); else
    the most trials any configuration has.
    """
    if override is not None:
        if override < 1:
            raise ValueError(f"--trials must be >= 1, got {override}")
        return override, "given on the command line"
    found = []
    for record in provenance:
        config = record.get("config")
        if not isinstance(config, Mapping):
            continue
        sections = [config] + [v for v in config.values() if isinstance(v, Mapping)]
        for section in sections:
            for key in ("trials", "n_trials", "seeds"):
                value = section.get(key)
                if isinstance(value, bool):
                    continue
                if isinstance(value, int) and key != "seeds":
                    found.append(value)
                elif isinstance(value, (list, tuple)) and value:
                    found.append(len(value))
    if found:
        return max(found), "the run's config (provenance)"
    counts = defaultdict(set)
    for run in runs:
        counts[(run.meta["dataset"],) + _config_key(run.meta)].add(run.meta["trial"])
    if not counts:
        return None, "no runs"
    return max(len(t) for t in counts.values()), "the most trials any configuration has"


def _pick_benchmark(configs: dict[tuple, list[Run]], preferred: tuple[int, str] | None,
                    variant: str | None = None) -> tuple[tuple, str, str]:
    """The benchmark configuration among those of one cell name: (key, note, stand_in).

    note says how it was chosen when that needs saying; stand_in is non-empty (the reason) when
    the benchmark configuration was not run and another fills its row. preferred: (n_B, where it
    comes from) of the benchmark when an n_B sweep was run. variant: the cell's variant, preferred
    among runs that differ only in variant (a no-shuffle run's own model over its one-epoch
    snapshot, which lands in the same cell).
    """
    full_runs = [k for k in configs if k[3] is None]
    if not full_runs:
        key = max(configs, key=lambda k: k[3])
        why = f"no run without a time budget: the largest budget ({key[3]:g} s) stands in"
        return key, why, why
    if len(full_runs) == 1:
        key = full_runs[0]
        if preferred is not None and key[2] is not None and key[2] != preferred[0]:
            why = f"n_B = {key[2]} stands in (the only n_B run; {preferred[1]} gives n_B = {preferred[0]}, not run)"
            return key, why, why
        return key, "", ""
    n_Bs = sorted({k[2] for k in full_runs if k[2] is not None})
    if not n_Bs:
        own = [k for k in full_runs if k[1] == variant]
        if len(own) == 1:
            return own[0], "", ""
        why = f"{len(full_runs)} configurations differ only in shuffle or variant: the first stands in"
        return full_runs[0], why, why
    if preferred is not None and preferred[0] in n_Bs:
        choice, why = preferred
        key = next(k for k in full_runs if k[2] == choice)
        return key, f"n_B = {choice} ({why}; sweep {n_Bs})", ""
    choice = max(n_Bs)
    why = f"n_B = {choice} stands in (the largest of the sweep {n_Bs}; " + (
        f"{preferred[1]} gives n_B = {preferred[0]}, not run)" if preferred is not None
        else "no benchmark n_B is set for it: the methods file's benchmark_n_B or the paper's)")
    return next(k for k in full_runs if k[2] == choice), why, why


def _expected(n_expected: int | None, variant_trials: Mapping[str, int], variant: str | None,
              budget_s: float | None) -> int | None:
    """The trials one configuration should have: the variant's (or the budget points') own count
    when the run gives it fewer (never more than the method's), else the method's."""
    if n_expected is None:
        return None
    if budget_s is not None and "budgets" in variant_trials:
        return min(n_expected, variant_trials["budgets"])
    return min(n_expected, variant_trials.get(variant or "base", n_expected))


def build_results(runs: list[Run], n_expected: int | None, trials_source: str = "",
                  preferred_n_B: Mapping[str, Mapping[str, tuple[int, str]]] | None = None,
                  variant_trials: Mapping[str, int] | None = None,
                  method_trials: Mapping[str, int] | None = None) -> ResultSet:
    """Cells and curves of every dataset in `runs`.

    preferred_n_B[dataset][method] = (n_B, where it comes from): the n_B that makes the benchmark
    cell when a sweep was run (the methods file's benchmark_n_B, else the paper's); without it, or
    when it was not run, the sweep's largest n_B stands in (`Cell.stand_in`). variant_trials: fewer
    expected trials per variant ("random_init", "no_shuffle") or for the budget points
    ("budgets"); method_trials: a method's own trial count where it is not `n_expected`. A
    baseline without a one-epoch run has no `@one_epoch` cell (its multi-epoch run is no stand-in).
    """
    preferred_n_B = preferred_n_B or {}
    variant_trials = dict(variant_trials or {})
    grouped: dict[str, dict[str, dict[tuple, list[Run]]]] = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))
    for run in runs:
        grouped[run.meta["dataset"]][cell_name(run.meta)][_config_key(run.meta)].append(run)

    cells: dict[str, dict[str, Cell]] = {}
    curves: dict[str, dict[str, list[Cell]]] = {}
    for dataset, by_name in grouped.items():
        prefs = preferred_n_B.get(dataset, {})
        cells[dataset], curves[dataset] = {}, {}
        for name, configs in sorted(by_name.items()):
            method, _, variant = name.partition("@")
            key, note, stand_in = _pick_benchmark(configs, prefs.get(method), variant or None)
            own = (method_trials or {}).get(method, n_expected)
            cells[dataset][name] = summarise(name, dataset, configs[key],
                                             _expected(own, variant_trials, variant or None, key[3]),
                                             _config_dict(key), note, stand_in)
            curve = _curve(dataset, name, configs,
                           lambda k, v=variant or None, n=own: _expected(n, variant_trials, v, k[3]))
            if curve:
                curves[dataset][name] = curve
    return ResultSet(cells, curves, n_expected, trials_source)


def role_view(results: ResultSet, role_cell: Callable[[str], str | None],
              order: Callable[[str], Any] = str) -> ResultSet:
    """`results` keyed by the paper's cell names: cell `m@v` under `role_cell("m@v")` (e.g.
    "kernel_ours" -> "ours"); cells without a role are left out. The Cells keep their own names,
    so the claims' numbers say which method decided them. When two cells would take one name, the
    first in `order` wins.
    """
    cells: dict[str, dict[str, Cell]] = {}
    curves: dict[str, dict[str, list[Cell]]] = {}
    for target, source in ((cells, results.cells), (curves, results.curves)):
        for dataset, by_name in source.items():
            view = target.setdefault(dataset, {})
            for name in sorted(by_name, key=order):
                role = role_cell(name)
                if role is not None and role not in view:
                    view[role] = by_name[name]
    return ResultSet(cells, curves, results.n_expected, results.trials_source)


def _config_dict(key: tuple) -> dict[str, Any]:
    return dict(zip(("method", "variant", "n_B", "budget_s", "shuffle"), key))


def _curve(dataset: str, name: str, configs: dict[tuple, list[Run]],
           n_expected: Callable[[tuple], int | None]) -> list[Cell]:
    """The trade-off points of one cell name: over its time budgets if it has budget runs (the
    baselines' checkpoints), else over its n_B sweep (two points at least)."""
    keys = [k for k in configs if k[3] is not None]
    if not keys:
        keys = [k for k in configs if k[2] is not None]
        if len(keys) < 2:
            return []
    points = []
    for key in keys:
        cell = summarise(name, dataset, configs[key], n_expected(key), _config_dict(key))
        if cell.stat("after_acquisition_s").mean is None:
            # Its budget is not its time (the clock stops at the first step past it, and the
            # stored-map pass is not in it): without timing rows the point has no time.
            cell.note = "no timing rows: no time"
        points.append(cell)
    return sorted(points, key=lambda c: (time_of(c, "after_acquisition_s") or 0.0,
                                         c.config["n_B"] or 0, c.config["budget_s"] or 0))


def time_of(cell: Cell, key: str = "after_acquisition_s") -> float | None:
    """The time a comparison uses: the median over trials (one slow trial on a loaded machine
    does not move it), or the mean where no median is known (the paper's numbers)."""
    stat = cell.stat(key)
    return stat.median if stat.median is not None else stat.mean


def stream_time(cell: Cell) -> float | None:
    """The time a stream comparison uses: a stream run's median time from the last frame to a
    ready model; for any other cell its time after acquisition (`time_of`)."""
    if cell.config.get("variant") == STREAM_VARIANT:
        return cell.stat("last_frame_to_model_s").median
    return time_of(cell)


def nearest_point(points: list[Cell], seconds: float, key: str) -> Cell | None:
    """The point of a trade-off curve whose time after acquisition (`time_of`: its median over
    trials) is nearest `seconds`.

    Only points that have both `key` and timing rows count; ties go to the earlier (shorter) point.
    """
    usable = [c for c in points if c.stat(key).mean is not None and time_of(c) is not None]
    if not usable:
        return None
    return min(usable, key=lambda c: abs(time_of(c) - seconds))


STREAM_VARIANT = "stream"


def stream_point(results: ResultSet, dataset: str, name: str, n_B: int) -> Cell | None:
    """The cell of `name` in the stream setting with `n_B` Minibootstrap batches: its stream run
    (`name@stream`, trained from frames arriving at a rate) where it has one with that n_B and a
    measured time from the last frame, else the n_B point of its curve, else its benchmark cell."""
    streamed = results.cell(dataset, f"{name}@{STREAM_VARIANT}")
    if streamed is not None and streamed.config.get("n_B") == n_B and stream_time(streamed) is not None:
        return streamed
    point = next((c for c in results.curves.get(dataset, {}).get(name, []) if c.config.get("n_B") == n_B), None)
    if point is None:
        cell = results.cell(dataset, name)
        point = cell if cell is not None and cell.config.get("n_B") == n_B else None
    return point
