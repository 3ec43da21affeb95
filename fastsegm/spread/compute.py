"""The spread of every mAP: results.csv of each pre-training seed -> one row per configuration and mAP.

A configuration is what a results.csv row measures, less its trial and run: (dataset, method,
head, variant, model, n_B, budget_s, shuffle). For each configuration and mAP, with seed s giving
trials x_s1 .. x_sk (k may differ between seeds):

    mean                  mean over seeds of the seed's trial mean m_s (each seed weighs the same)
    std_across_seeds      sample std (ddof 1) of the m_s: the pre-training seed's effect (empty with one seed)
    std_across_seeds_low95, std_across_seeds_high95
                          the 95 % confidence interval of the std the seeds are a sample of, from the
                          chi-square distribution of the sample variance of n_seeds normal values
                          (n_seeds - 1 degrees of freedom): with three seeds a sample std s says
                          [0.52 s, 6.28 s]: how little three seeds can say against a spread target
    mean_std_within_seed  mean over seeds with 2+ trials of the sample std of their x_s: the trials'
                          effect under one network (empty when no seed has 2 trials)
    min, max              the lowest and highest single trial over every seed
    n_seeds, n_trials     seeds that measured it, trials over all of them

Sample (n - 1) standard deviations because seeds and trials are samples of what another seed
would give. Torch-free.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import statistics
from pathlib import Path
from typing import Any, Sequence

from fastsegm.reporting.collect import METRIC_KEYS

#: The meta fields that name a configuration (RunMeta.FIELDS less run, trial and seed).
CONFIG_FIELDS = ("dataset", "method", "head", "variant", "model", "n_B", "budget_s", "shuffle")
STAT_FIELDS = ("n_seeds", "n_trials", "mean", "std_across_seeds", "std_across_seeds_low95",
               "std_across_seeds_high95", "mean_std_within_seed", "min", "max")
SPREAD_COLUMNS = (*CONFIG_FIELDS, "metric", *STAT_FIELDS, "pretrain_seeds")


@functools.lru_cache(maxsize=None)  # one pair per seed count, asked twice for every row
def std_interval_factors(n: int, coverage: float = 0.95) -> tuple[float, float]:
    """(low, high) such that [low * s, high * s] is the `coverage` confidence interval of a normal
    population's std from the sample std s of n >= 2 values: sqrt((n - 1) / chi2 quantile)."""
    from scipy.stats import chi2

    if n < 2:
        raise ValueError(f"a std interval needs at least 2 values, got {n}")
    tail = (1 - coverage) / 2
    return (math.sqrt((n - 1) / chi2.ppf(1 - tail, n - 1)), math.sqrt((n - 1) / chi2.ppf(tail, n - 1)))


def _std_interval(std: float | None, n: int) -> tuple[float | None, float | None]:
    if std is None:
        return None, None
    low, high = std_interval_factors(n)
    return low * std, high * std


@dataclasses.dataclass(frozen=True)
class Spread:
    """The spread of one mAP of one configuration (module doc); None where undefined."""

    config: dict[str, Any]
    metric: str
    by_seed: dict[int, list[float]]

    @property
    def n_seeds(self) -> int:
        return len(self.by_seed)

    @property
    def n_trials(self) -> int:
        return sum(len(values) for values in self.by_seed.values())

    @property
    def seed_means(self) -> list[float]:
        return [statistics.fmean(values) for values in self.by_seed.values()]

    @property
    def mean(self) -> float:
        return statistics.fmean(self.seed_means)

    @property
    def std_across_seeds(self) -> float | None:
        means = self.seed_means
        return statistics.stdev(means) if len(means) > 1 else None

    @property
    def std_across_seeds_low95(self) -> float | None:
        return _std_interval(self.std_across_seeds, self.n_seeds)[0]

    @property
    def std_across_seeds_high95(self) -> float | None:
        return _std_interval(self.std_across_seeds, self.n_seeds)[1]

    @property
    def mean_std_within_seed(self) -> float | None:
        stds = [statistics.stdev(values) for values in self.by_seed.values() if len(values) > 1]
        return statistics.fmean(stds) if stds else None

    @property
    def min(self) -> float:
        return min(min(values) for values in self.by_seed.values())

    @property
    def max(self) -> float:
        return max(max(values) for values in self.by_seed.values())

    def row(self) -> dict[str, Any]:
        return {**self.config, "metric": self.metric, **{k: getattr(self, k) for k in STAT_FIELDS},
                "pretrain_seeds": " ".join(str(s) for s in self.by_seed)}


def _config_key(record: dict[str, Any]) -> tuple:
    meta = {**record["meta"], "model": record["model"]}
    return tuple(meta.get(k) for k in CONFIG_FIELDS)


def spread_of(results: Sequence[str | os.PathLike], seeds: Sequence[int]) -> list[Spread]:
    """The spread of every mAP of every configuration in `results` (one results.csv per seed,
    `seeds[i]` the pre-training seed of `results[i]`), in the order the configurations first
    appear, then METRIC_KEYS order.

    Raises ValueError when the counts differ, a seed repeats, or a file has one configuration's
    trial twice (naming the file and row); the readers' errors for a missing or bad results.csv.
    """
    from fastsegm.reporting.tidy import read_results_csv

    if len(results) != len(seeds):
        raise ValueError(f"{len(results)} results file(s) for {len(seeds)} pre-training seed(s) {list(seeds)}: "
                         "give one seed per results.csv, in the same order")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"pre-training seeds {list(seeds)} repeat a seed")
    trials: dict[tuple, dict[int, dict[int | None, dict[str, Any]]]] = {}
    for path, seed in zip(results, seeds):
        for record in read_results_csv(Path(path)):
            per_seed = trials.setdefault(_config_key(record), {}).setdefault(int(seed), {})
            trial = record["meta"].get("trial")
            if trial in per_seed:
                raise ValueError(f"{record['path']}: trial {trial} of this configuration is also "
                                 f"{per_seed[trial]['path']}; one row per trial")
            per_seed[trial] = record
    spreads = []
    for key, per_seed in trials.items():
        config = dict(zip(CONFIG_FIELDS, key))
        for metric in METRIC_KEYS:
            by_seed = {seed: [float(r[metric]) for r in rows.values()] for seed, rows in per_seed.items()}
            spreads.append(Spread(config, metric, by_seed))
    return spreads


def is_missing(value: Any) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))
