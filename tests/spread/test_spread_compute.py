"""fastsegm.spread: the spread of every mAP across pre-training seeds and trials, on hand-written
results.csv files whose statistics are worked out by hand in the comments."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from fastsegm.cli import main
from fastsegm.provenance import RunMeta
from fastsegm.reporting.collect import METRIC_KEYS
from fastsegm.spread.compute import spread_of

COLUMNS = [*RunMeta.FIELDS, "model", *METRIC_KEYS]

#: mAP50_segm of Ours (model_nB10) per pre-training seed, one value per trial.
OURS = {0: [40.0, 42.0, 44.0], 1: [50.0, 52.0, 54.0], 2: [45.0, 46.0, 47.0]}
#: mAP50_segm of store features: one trial per seed (so no within-seed std).
STORE = {0: [30.0], 1: [33.0], 2: [36.0]}


def _row(run: str, method: str, model: str, trial: int, segm: float, **meta) -> dict:
    # The other mAPs are offsets of mAP50_segm: their spreads are the same, their means shifted.
    values = {"mAP50_bbox": segm + 10, "mAP50_segm": segm, "mAP70_bbox": segm - 10, "mAP70_segm": segm - 20}
    return {"run": run, "dataset": "synth_ycbv", "method": method, "head": meta.get("head", ""),
            "variant": meta.get("variant", ""), "trial": trial, "seed": trial, "n_B": meta.get("n_B", ""),
            "budget_s": "", "shuffle": meta.get("shuffle", ""), "model": model, **values}


def _write(path: Path, rows: list[dict]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    return path


def _seed_files(tmp_path: Path, seeds=(0, 1, 2), ho3d_only_seed0: bool = False) -> list[Path]:
    files = []
    for seed in seeds:
        run = f"tiny_p{seed}"
        rows = [_row(run, "ours", "model_nB10", t, v, head="falkon", n_B=10, shuffle="true")
                for t, v in enumerate(OURS[seed])]
        rows += [_row(run, "store_features", "model", 0, STORE[seed][0])]
        if ho3d_only_seed0 and seed == 0:
            rows.append({**_row(run, "full", "model", 0, 20.0), "dataset": "synth_ho3d"})
        files.append(_write(tmp_path / run / "results.csv", rows))
    return files


def _find(spreads, method: str, metric: str = "mAP50_segm", dataset: str = "synth_ycbv"):
    [found] = [s for s in spreads if s.config["method"] == method and s.metric == metric
               and s.config["dataset"] == dataset]
    return found


def test_ours_across_seeds_and_trials(tmp_path):
    spreads = spread_of(_seed_files(tmp_path), [0, 1, 2])
    ours = _find(spreads, "ours")
    # Seed means 42, 52, 46 -> mean 140 / 3; deviations -14/3, 16/3, -2/3 -> squares sum 456/9,
    # over n - 1 = 2: 25.333..., std 5.0332. Within-seed stds 2, 2, 1 -> mean 5/3.
    assert ours.mean == pytest.approx(140 / 3)
    assert ours.std_across_seeds == pytest.approx(math.sqrt(76 / 3))
    assert ours.std_across_seeds == pytest.approx(5.0332, abs=1e-4)
    assert ours.mean_std_within_seed == pytest.approx(5 / 3)
    # 95 % interval of the std: sqrt(2 / chi2(0.975, 2)) = sqrt(2 / 7.3778) and
    # sqrt(2 / chi2(0.025, 2)) = sqrt(2 / 0.050636) times the sample std.
    assert ours.std_across_seeds_low95 == pytest.approx(math.sqrt(76 / 3) * math.sqrt(2 / 7.3778), rel=1e-4)
    assert ours.std_across_seeds_high95 == pytest.approx(math.sqrt(76 / 3) * math.sqrt(2 / 0.050636), rel=1e-4)
    assert (ours.min, ours.max, ours.n_seeds, ours.n_trials) == (40.0, 54.0, 3, 9)
    assert ours.config == {"dataset": "synth_ycbv", "method": "ours", "head": "falkon", "variant": None,
                           "model": "model_nB10", "n_B": 10, "budget_s": None, "shuffle": True}
    # mAP70_bbox is mAP50_segm - 10 in every row: the same spread, the mean 10 lower.
    shifted = _find(spreads, "ours", "mAP70_bbox")
    assert shifted.mean == pytest.approx(140 / 3 - 10)
    assert shifted.std_across_seeds == pytest.approx(ours.std_across_seeds)


def test_the_std_interval_needs_two_values():
    from fastsegm.spread.compute import std_interval_factors

    low, high = std_interval_factors(5)
    assert low < 1 < high and high - low < std_interval_factors(3)[1] - std_interval_factors(3)[0]
    with pytest.raises(ValueError, match="at least 2 values, got 1"):
        std_interval_factors(1)


def test_one_trial_per_seed_has_no_within_seed_std(tmp_path):
    store = _find(spread_of(_seed_files(tmp_path), [0, 1, 2]), "store_features")
    # 30, 33, 36: mean 33, sample std 3; no seed has two trials.
    assert (store.mean, store.std_across_seeds, store.mean_std_within_seed) == (33.0, 3.0, None)
    assert (store.n_seeds, store.n_trials, store.min, store.max) == (3, 3, 30.0, 36.0)


def test_a_configuration_one_seed_lacks_counts_the_seeds_it_has(tmp_path):
    spreads = spread_of(_seed_files(tmp_path, ho3d_only_seed0=True), [0, 1, 2])
    full = _find(spreads, "full", dataset="synth_ho3d")
    assert (full.n_seeds, full.mean, full.std_across_seeds, full.mean_std_within_seed) == (1, 20.0, None, None)
    assert (full.std_across_seeds_low95, full.std_across_seeds_high95) == (None, None)
    assert len(spreads) == 3 * len(METRIC_KEYS)


def test_one_seed_is_the_spread_across_trials(tmp_path):
    ours = _find(spread_of(_seed_files(tmp_path, seeds=(1,)), [1]), "ours")
    assert (ours.mean, ours.std_across_seeds, ours.mean_std_within_seed, ours.n_seeds) == (52.0, None, 2.0, 1)


def test_bad_input_names_the_file(tmp_path):
    files = _seed_files(tmp_path)
    with pytest.raises(ValueError, match="3 results file.*2 pre-training seed"):
        spread_of(files, [0, 1])
    with pytest.raises(ValueError, match="repeat"):
        spread_of(files, [0, 0, 1])
    twice = _write(tmp_path / "twice.csv", [_row("x", "ours", "model_nB10", 0, 40.0)] * 2)
    with pytest.raises(ValueError, match=r"twice\.csv:3 .*trial 0 .*twice\.csv:2"):
        spread_of([twice], [0])
    with pytest.raises(FileNotFoundError, match="missing.csv"):
        spread_of([tmp_path / "missing.csv"], [0])


def test_the_command_writes_both_files(tmp_path, capsys):
    files = [str(f) for f in _seed_files(tmp_path)]
    out_csv, out_md = tmp_path / "spread.csv", tmp_path / "spread.md"
    assert main(["spread", "--results", *files, "--pretrain-seeds", "0", "1", "2",
                 "--out-csv", str(out_csv), "--out-md", str(out_md)]) == 0
    rows = list(csv.DictReader(out_csv.open()))
    assert len(rows) == 2 * len(METRIC_KEYS)
    ours = next(r for r in rows if r["method"] == "ours" and r["metric"] == "mAP50_segm")
    assert (ours["mean"], ours["std_across_seeds"], ours["mean_std_within_seed"]) == ("46.6667", "5.0332", "1.6667")
    assert (ours["n_seeds"], ours["n_trials"], ours["min"], ours["max"], ours["pretrain_seeds"]) == (
        "3", "9", "40.0", "54.0", "0 1 2")
    store = next(r for r in rows if r["method"] == "store_features" and r["metric"] == "mAP50_segm")
    assert store["mean_std_within_seed"] == ""  # undefined with one trial per seed: an empty cell
    md = out_md.read_text()
    assert "## synth_ycbv" in md
    assert "| ours | base | model_nB10 | 56.67 ± 5.03 (1.67) | 46.67 ± 5.03 (1.67) |" in md
    assert "a std s across 3 seeds puts the std of the seed's effect in [0.52 s, 6.28 s]" in md
    assert (ours["std_across_seeds_low95"], ours["std_across_seeds_high95"]) == ("2.6206", "31.6325")
    assert "| store_features | base | model | 43.00 ± 3.00 (—) |" in md and md.rstrip().endswith("| 3 × 1 |")


def test_the_tables_show_what_every_seed_measured(tmp_path):
    """A run's own seed is the whole run: its extra configurations stay in spread.csv, not in the tables."""
    from fastsegm.spread.write import spread_md_text

    spreads = spread_of(_seed_files(tmp_path, ho3d_only_seed0=True), [0, 1, 2])
    md = spread_md_text(spreads, [0, 1, 2], ["a.csv", "b.csv", "c.csv"])
    assert "## synth_ho3d" not in md and "## synth_ycbv" in md
    assert "with 1 more configuration that only some seeds measured" in md
