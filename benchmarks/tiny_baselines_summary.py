"""Summary of benchmarks/run_tiny_baselines.sh: per dataset and baseline, the four mAPs and the train
time of the selected model, the shuffling ablation (1 epoch shuffled / in stream order) and the
time-budget points. Reads the metrics JSON and timing CSVs under OUT/finetune with
fastsegm.reporting.collect (the report's own reader); writes OUT/baselines_summary.csv.

    python benchmarks/tiny_baselines_summary.py --out results/tiny
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from fastsegm.reporting.collect import collect

METRICS = ("mAP50_bbox", "mAP50_segm", "mAP70_bbox", "mAP70_segm")


def _label(meta: dict) -> str:
    if meta["budget_s"] is not None:
        return f"budget {meta['budget_s']:g} s"
    if meta["variant"]:
        return meta["variant"]
    return "selected"


def summary(out: Path) -> None:
    found = collect(out / "finetune")
    seconds: dict[tuple, dict[str, float]] = {}
    for row in found.timings:
        key = tuple(row[k] for k in ("dataset", "method", "variant", "budget_s", "shuffle"))
        seconds.setdefault(key, {})[row["phase"]] = row["seconds"]
    rows = []
    for record in found.metrics:
        meta = record["meta"]
        key = tuple(meta[k] for k in ("dataset", "method", "variant", "budget_s", "shuffle"))
        phases = seconds.get(key, {})
        rows.append({"dataset": meta["dataset"], "baseline": meta["method"], "model": _label(meta),
                     "shuffle": meta["shuffle"], **{k: round(record[k], 2) for k in METRICS},
                     "finetune_s": round(phases.get("finetune", float("nan")), 2),
                     "store_features_s": round(phases["store_features"], 2) if "store_features" in phases else "",
                     "train_time_s": round(sum(phases.values()), 2) if phases else ""})
    order = {"selected": 0, "one_epoch": 1, "no_shuffle": 2}
    rows.sort(key=lambda r: (r["dataset"], r["baseline"], order.get(r["model"], 3),
                             float(r["model"].split()[1]) if r["model"].startswith("budget") else 0))
    with open(out / "baselines_summary.csv", "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    for row in rows:
        print(f"{row['dataset']:11s} {row['baseline']:15s} {row['model']:13s} "
              + " ".join(f"{k[3:]} {row[k]:6.2f}" for k in METRICS)
              + f" | train {row['train_time_s']} s (store {row['store_features_s'] or '-'})")
    print(f"\nwritten: {out / 'baselines_summary.csv'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, type=Path)
    summary(parser.parse_args().out)


if __name__ == "__main__":
    main()
