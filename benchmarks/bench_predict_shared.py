"""Benchmark: predicting a training folder's n_B sweep in one process with a shared trunk.

Builds (once, kept under --work) synthetic data with `fastsegm synth`, a small tiny_c4 pre-trained
for a few hundred steps, and one trial of a protocol over an n_B sweep (`fastsegm train`, 4 models
by default). Then times, each --repeats times (median reported):
  per_model_processes   one `fastsegm predict --model` process per model (the old way; process
                        start, torch import and network load included)
  one_process           one `fastsegm predict --models models.json` process (the new way)
  per_model_in_process  `fastsegm.predict.predict_split` per model in this process
  shared_in_process     `fastsegm.predict.predict_index` in this process
and checks that every way writes byte-identical predictions. Writes every run and the medians
(with the speed-up of each way against its per-model counterpart) to --out.

    python benchmarks/bench_predict_shared.py                         # tiny data, ours, n_B 2,3,4,5
    python benchmarks/bench_predict_shared.py --protocol oos --repeats 1
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

COLUMNS = ("case", "repeat", "seconds", "speedup", "protocol", "n_models", "n_images", "scale", "threads",
           "cpu", "python")
#: The pairs compared: (per-model way, shared way).
PAIRS = (("per_model_processes", "one_process"), ("per_model_in_process", "shared_in_process"))
#: A tiny_c4 small enough to pre-train in seconds (the width of the test suite's micro network).
PRESET_OPTIONS = {"width": 32, "head_width": 64, "bottleneck": 16, "mask_width": 16,
                  "rpn_post_nms_top_n_train": 100, "box_batch_size_per_image": 32}
DATASET = "synth_ycbv"


def fastsegm_command() -> list[str]:
    """The `fastsegm` console script of this interpreter's environment (else the one on PATH)."""
    beside = Path(sys.executable).with_name("fastsegm")
    found = str(beside) if beside.is_file() else shutil.which("fastsegm")
    if found is None:
        raise SystemExit("no `fastsegm` command found: `pip install -e .` the project first")
    return [found]


def run(argv: list[str]) -> float:
    """Run a command, failing loudly; return its wall seconds (process start included)."""
    began = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - began


def prepare(work: Path, args: argparse.Namespace, fs: list[str]) -> tuple[Path, Path]:
    """Data, splits, a pre-trained network and one trained sweep under `work` (each step skipped
    when its output exists). Returns (the training folder, the test split)."""
    import yaml

    data, splits = work / "data", work / "splits"
    if not (data / "synth.done").is_file():
        run([*fs, "-q", "synth", "--scale", args.scale, "--seed", "0", "--out", str(data),
             "--only", f"synth_feature,{DATASET}"])
        (data / "synth.done").write_text("")
    for name in ("synth_feature", DATASET):
        if not (splits / name / "test.txt").is_file():
            run([*fs, "-q", "splits", "--dataset", name, "--root", str(data / name), "--out", str(splits / name)])
    pretrained = work / "pretrained.pt"
    if not pretrained.is_file():
        config = work / "pretrain.yaml"
        config.write_text(yaml.safe_dump({"iterations": args.pretrain_iterations, "batch_size": 2,
                                          "warmup_iterations": 10, "checkpoint_every": 10_000,
                                          "preset_options": PRESET_OPTIONS}))
        run([*fs, "-q", "pretrain", "--dataset", "synth_feature", "--root", str(data / "synth_feature"),
             "--train-split", str(splits / "synth_feature" / "train.txt"), "--config", str(config),
             "--out", str(pretrained), "--seed", "0", "--threads", str(args.threads)])
    trained = work / f"train_{args.protocol}"
    if not (trained / "models.json").is_file():
        method = work / "method.yaml"
        method.write_text(yaml.safe_dump({"defaults": {"BS": args.bs, "heads": {
            name: {"M": args.centres} for name in ("rpn", "detection", "segmentation")}}}))
        run([*fs, "-q", "train", "--protocol", args.protocol, "--model", str(pretrained), "--dataset", DATASET,
             "--root", str(data / DATASET), "--train-split", str(splits / DATASET / "train.txt"),
             "--config", str(method),
             "--seed", "0", "--trial", "0", "--n-b", args.n_b, "--out", str(trained), "--run", "bench",
             "--threads", str(args.threads)])
    return trained, splits / DATASET / "test.txt"


def time_cases(trained: Path, test: Path, data: Path, out: Path, args: argparse.Namespace,
               fs: list[str]) -> dict[str, list[float]]:
    """Seconds of each case per repeat; the predictions of every case are compared byte for byte."""
    import torch

    from fastsegm.model_index import read_models_index
    from fastsegm.predict import predict_index, predict_split

    torch.set_num_threads(args.threads)
    entries = read_models_index(trained / "models.json")
    common = ["--dataset", DATASET, "--root", str(data), "--split", str(test), "--threads", str(args.threads)]
    seconds: dict[str, list[float]] = {case: [] for pair in PAIRS for case in pair}
    for repeat in range(args.repeats):
        folders = {case: out / f"r{repeat}_{case}" for case in seconds}
        seconds["per_model_processes"].append(sum(
            run([*fs, "-q", "predict", "--model", str(e["path"]), "--out",
                 str(folders["per_model_processes"] / f"{e['name']}.json"), *common]) for e in entries))
        seconds["one_process"].append(run([*fs, "-q", "predict", "--models", str(trained / "models.json"),
                                           "--out-dir", str(folders["one_process"]), *common]))
        began = time.perf_counter()
        for entry in entries:
            predict_split(entry["path"], DATASET, data, test, folders["per_model_in_process"] / f"{entry['name']}.json",
                          device="cpu", progress=False)
        seconds["per_model_in_process"].append(time.perf_counter() - began)
        began = time.perf_counter()
        predict_index(trained / "models.json", DATASET, data, test, folders["shared_in_process"], device="cpu",
                      progress=False)
        seconds["shared_in_process"].append(time.perf_counter() - began)
        for entry in entries:
            contents = {(folder / f"{entry['name']}.json").read_bytes() for folder in folders.values()}
            if len(contents) != 1:
                raise SystemExit(f"{entry['name']}: the ways of predicting disagree (repeat {repeat})")
        print(f"repeat {repeat}: " + ", ".join(f"{case} {values[-1]:.2f} s" for case, values in seconds.items()),
              flush=True)
    return seconds


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", default="tiny", choices=("micro", "tiny"), help="synthetic scale (default tiny)")
    parser.add_argument("--protocol", default="ours", help="protocol trained (default ours)")
    parser.add_argument("--n-b", default="2,3,4,5", help="the n_B sweep: one model each (default 2,3,4,5)")
    parser.add_argument("--bs", type=int, default=200, help="Minibootstrap batch size of the training run")
    parser.add_argument("--centres", type=int, default=200, help="Nystrom centres M of every module")
    parser.add_argument("--pretrain-iterations", type=int, default=300)
    parser.add_argument("--threads", type=int, default=1, help="torch threads of every step (default 1)")
    parser.add_argument("--repeats", type=int, default=3, help="runs per case; the median is reported")
    parser.add_argument("--work", default="results/bench/predict_shared_work",
                        help="data, models and predictions (reused when present)")
    parser.add_argument("--out", default="results/bench/predict_shared.csv", help="CSV of every run")
    args = parser.parse_args(argv)

    from fastsegm.atomic import atomic_open

    fs = fastsegm_command()
    work = Path(args.work) / args.scale
    trained, test = prepare(work, args, fs)
    predictions = work / f"predictions_{args.protocol}"
    shutil.rmtree(predictions, ignore_errors=True)
    seconds = time_cases(trained, test, work / "data" / DATASET, predictions, args, fs)
    n_models = len(json.loads((trained / "models.json").read_text())["models"])
    n_images = sum(1 for line in test.read_text().splitlines() if line.strip())
    base = {"protocol": args.protocol, "n_models": n_models, "n_images": n_images, "scale": args.scale,
            "threads": args.threads, "cpu": platform.processor() or platform.machine(),
            "python": platform.python_version()}
    rows = [{"case": case, "repeat": r, "seconds": round(s, 3), "speedup": "", **base}
            for case, values in seconds.items() for r, s in enumerate(values)]
    medians = {case: statistics.median(values) for case, values in seconds.items()}
    for alone, shared in PAIRS:
        for case in (alone, shared):
            rows.append({"case": case, "repeat": "median", "seconds": round(medians[case], 3),
                         "speedup": round(medians[alone] / medians[case], 3), **base})
        print(f"{alone} {medians[alone]:.2f} s vs {shared} {medians[shared]:.2f} s: "
              f"x{medians[alone] / medians[shared]:.2f} ({n_models} models, {n_images} images, "
              f"{args.threads} thread(s))")
    os.makedirs(Path(args.out).parent, exist_ok=True)
    if Path(args.out).is_file():  # keep the rows of other protocols and scales
        with open(args.out, newline="", encoding="utf-8") as handle:
            kept = [row for row in csv.DictReader(handle)
                    if (row.get("protocol"), row.get("scale")) != (args.protocol, args.scale)]
        rows = kept + rows
    with atomic_open(args.out, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
