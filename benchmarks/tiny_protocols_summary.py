"""Helpers of benchmarks/run_tiny_protocols.sh: a random-init twin of a pre-trained model, and the summary.

    python benchmarks/tiny_protocols_summary.py random-init --like MODEL.pt --out RANDOM.pt
    python benchmarks/tiny_protocols_summary.py summary --out DIR --config METHOD.yaml [--threads 2] [--no-random]

`summary` reads DIR/{train,metrics}/... as the shell script writes them and prints, per dataset and
protocol: the four mAPs (test split, benchmark n_B) on the pre-trained and on the random network,
the seconds per phase, Train Time, time after acquisition, each pass's images per second against
a like-for-like forward pass of the same network on the same training images
(bench_extract.like_for_like_forward: transform, backbone, RPN in test mode, box head on all
proposals + GT, mask head on GT), and the cache size per image. Written to DIR/summary.csv too.
"""

from __future__ import annotations

import argparse
import csv
import importlib.util
import json
import time
from pathlib import Path

DATASETS = ("synth_ycbv", "synth_ho3d")
PROTOCOLS = ("ours", "ours_serial", "oos")
METRICS = ("mAP50_bbox", "mAP50_segm", "mAP70_bbox", "mAP70_segm")


def random_init(like: str, out: str, seed: int) -> None:
    """A "pretrained" model file of `like`'s preset with random weights (seeded)."""
    from fastsegm.models.random_init import write_random_init

    write_random_init(like, out, seed)
    print(f"random-init twin of {like} -> {out}")


def _forward_fps(model_path: Path, dataset: str, root: Path, split: Path) -> float:
    """Images per second of bench_extract's like-for-like forward pass on the training split."""
    from fastsegm.data import open_split
    from fastsegm.models import load_pretrained

    spec = importlib.util.spec_from_file_location("bench_extract", Path(__file__).with_name("bench_extract.py"))
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    model, taps, _ = load_pretrained(model_path)
    samples = list(open_split(dataset, root, split, train=True, progress=False))
    bench.like_for_like_forward(model, taps, samples[:2])  # warm-up
    began = time.perf_counter()
    bench.like_for_like_forward(model, taps, samples)
    return len(samples) / (time.perf_counter() - began)


def summary(out: Path, threads: int, config: list[str], random: bool = True) -> None:
    import torch

    from fastsegm.models.model_file import load_model_file
    from fastsegm.protocols.method_config import load_method_config, resolve_protocol_config

    torch.set_num_threads(threads)
    rows = []
    pretrained = load_model_file(out / "models" / "tiny_c4.pt").metadata
    print(f"pre-training: {pretrained['iteration']} steps, {pretrained['train_seconds']:.1f} s of training "
          f"({pretrained['provenance']['device']})")
    for dataset in DATASETS:
        fps_forward = _forward_fps(out / "models" / "tiny_c4.pt", dataset, out / "data" / dataset,
                                   out / "splits" / dataset / "train.txt")
        print(f"\n{dataset}: like-for-like forward {fps_forward:.1f} img/s")
        for protocol in PROTOCOLS:
            train_dir = out / "train" / dataset / protocol
            bench = str(resolve_protocol_config(load_method_config(config), dataset, protocol)["benchmark_n_B"])
            heads = load_model_file(train_dir / f"model_nB{bench}.pt").metadata["metadata"]
            found = {"dataset": dataset, "protocol": protocol, "n_B": int(bench)}
            for tag in ("pretrained", "random") if random else ("pretrained",):
                metrics = json.loads((out / "metrics" / tag / dataset / f"{protocol}_nB{bench}.json").read_text())
                found.update({f"{tag}_{k}": round(metrics[k], 2) for k in METRICS})
            found.update({f"s_{phase}": round(s, 2) for phase, s in heads["phases"].items()})
            found["train_time_s"] = round(heads["train_time_s"], 2)
            found["after_acquisition_s"] = round(heads["after_acquisition_s"], 2)
            found["cache_read_s"] = round(heads["cache_read_seconds"], 2)
            passes = []
            for record in heads["passes"]:
                fps = record["n_images"] / max(record["seconds"], 1e-9)
                passes.append(f"{record['phase']}[{'+'.join(record['modules'])}] {fps:.1f} img/s "
                              f"(x{fps / fps_forward:.2f} of forward), {record['bytes_per_image'] / 1e6:.3f} MB/img")
                found[f"fps_{record['phase']}"] = round(fps, 2)
                found[f"fps_ratio_{record['phase']}"] = round(fps / fps_forward, 3)
                found[f"mb_per_image_{record['phase']}"] = round(record["bytes_per_image"] / 1e6, 4)
            rows.append(found)
            print(f"  {protocol:12s} n_B={bench:>2s}  pretrained segm50 {found['pretrained_mAP50_segm']:6.2f} "
                  f"bbox50 {found['pretrained_mAP50_bbox']:6.2f} segm70 {found['pretrained_mAP70_segm']:6.2f} "
                  f"bbox70 {found['pretrained_mAP70_bbox']:6.2f}"
                  + (f" | random segm50 {found['random_mAP50_segm']:6.2f}" if random else ""))
            print(f"  {'':12s} Train Time {found['train_time_s']:.1f} s, after acquisition "
                  f"{found['after_acquisition_s']:.1f} s: " + ", ".join(f"{p} {s:.1f}" for p, s in heads["phases"].items()))
            for line in passes:
                print(f"  {'':12s} {line}")
    columns = sorted({key for row in rows for key in row}, key=lambda k: (k not in ("dataset", "protocol", "n_B"), k))
    with open(out / "summary.csv", "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)
    print(f"\nwritten: {out / 'summary.csv'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    twin = sub.add_parser("random-init")
    twin.add_argument("--like", required=True)
    twin.add_argument("--out", required=True)
    twin.add_argument("--seed", type=int, default=0)
    report = sub.add_parser("summary")
    report.add_argument("--out", required=True, type=Path)
    report.add_argument("--threads", type=int, default=2)
    report.add_argument("--config", action="append", required=True, help="the method config(s) of the run")
    report.add_argument("--no-random", action="store_true", help="the run skipped the random-init control")
    args = parser.parse_args()
    if args.command == "random-init":
        random_init(args.like, args.out, args.seed)
    else:
        summary(args.out, args.threads, args.config, random=not args.no_random)


if __name__ == "__main__":
    main()
