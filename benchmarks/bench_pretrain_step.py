"""Benchmark: what one tiny_c4 pre-training step costs, and its RoI pooling alone.

Timed side by side in one process, each a median over repeats of wall and process-CPU time:
- `roi_pool`: forward + backward of RoI pooling at the tiny step's sizes (4 images' 20x15 maps of
  128 channels; 512 boxes of 8x8 bins for the box head, 128 of 14x14 for the mask head) with
  torchvision's `roi_align` (sampling_ratio 1) and the `grid_sample` form tiny_c4 uses
  (`grid_roi_align`);
- `step`: one AdamW step of tiny_c4 on 4 FEATURE-TASK images with `PretrainConfig`'s learning
  rate, weight decay and gradient clipping (the pre-training step of `fastsegm.models.pretrain`,
  without its flips and schedule) for each RoI count per training image given (`--rois`; the RoI
  heads' cost grows with it).
The images are the tiny run's own (results/tiny after `snakemake --cores 2`, or --root / --split).

    python benchmarks/bench_pretrain_step.py --out results/bench/pretrain_step.csv
"""

from __future__ import annotations

import argparse
import csv
import statistics
import time
from pathlib import Path

import torch
from torchvision.ops import roi_align

from fastsegm.data import load_manifest, open_split
from fastsegm.determinism import configure_torch
from fastsegm.models.grid_roi_align import grid_roi_align
from fastsegm.models.presets import build_preset
from fastsegm.models.pretrain import PretrainConfig
from fastsegm.models.pretrain_data import EpochOrder, training_pair

COLUMNS = ("measure", "setting", "median_s", "median_cpu_s", "repeats", "ratio_to_first", "threads")


def _boxes(generator: torch.Generator, n: int, width: float = 160.0, height: float = 120.0) -> torch.Tensor:
    corner = torch.rand(n, 2, generator=generator) * torch.tensor([width - 12.0, height - 12.0])
    size = 4 + torch.rand(n, 2, generator=generator) * 60
    return torch.cat([corner, torch.minimum(corner + size, torch.tensor([width, height]))], dim=1)


def _median_seconds(work, repeats: int) -> tuple[float, float]:
    """Median wall and process-CPU seconds of `work()` over `repeats` calls after a warm-up call.
    CPU / (wall x threads) far below 1 means the machine was busy with other work."""
    work()  # warm-up: first calls allocate
    walls, cpus = [], []
    for _ in range(repeats):
        began, cpu_began = time.perf_counter(), time.process_time()
        work()
        walls.append(time.perf_counter() - began)
        cpus.append(time.process_time() - cpu_began)
    return statistics.median(walls), statistics.median(cpus)


def pooling_rows(repeats: int, threads: int) -> list[dict]:
    generator = torch.Generator().manual_seed(0)
    features = torch.randn(4, 128, 15, 20, generator=generator)
    pools = {"torchvision roi_align": lambda f, b, s, scale: roi_align(f, b, s, scale, sampling_ratio=1,
                                                                      aligned=False),
             "grid_sample (grid_roi_align)": grid_roi_align}
    rows = []
    for size, per_image in ((8, 128), (14, 32)):
        boxes = [_boxes(generator, per_image) for _ in range(4)]
        first = None
        for name, pool in pools.items():
            def work(pool=pool):
                f = features.clone().requires_grad_(True)
                pool(f, boxes, size, 1 / 8).sum().backward()
            seconds, cpu = _median_seconds(work, repeats)
            first = first or seconds
            rows.append({"measure": "roi_pool", "setting": f"{name}, {4 * per_image} boxes, {size}x{size}",
                         "median_s": seconds, "median_cpu_s": cpu, "repeats": repeats,
                         "ratio_to_first": seconds / first, "threads": threads})
    return rows


def step_rows(root: str, split: str, rois: list[int], steps: int, threads: int) -> list[dict]:
    manifest = load_manifest("synth_feature")
    dataset = open_split(manifest, root, split, train=True, progress=False)
    order = EpochOrder(len(dataset), 0)
    batches = [[training_pair(dataset[i], False, torch.device("cpu")) for i in order.batch(s, 4)]
               for s in range(steps + 1)]
    config = PretrainConfig()  # the tiny pre-training's optimizer settings
    rows, first = [], None
    for count in rois:
        torch.manual_seed(0)
        model, _ = build_preset("tiny_c4", max(manifest.classes) + 1, box_batch_size_per_image=count)
        model.train()
        parameters = [p for p in model.parameters() if p.requires_grad]
        optimizer = torch.optim.AdamW(parameters, lr=config.lr, weight_decay=config.weight_decay)
        position = iter(batches)

        def work():
            pairs = next(position)
            loss = sum(model([p[0] for p in pairs], [p[1] for p in pairs]).values())
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(parameters, config.grad_clip_norm)
            optimizer.step()
        seconds, cpu = _median_seconds(work, steps)
        first = first or seconds
        rows.append({"measure": "step", "setting": f"{count} RoIs per image", "median_s": seconds,
                     "median_cpu_s": cpu, "repeats": steps, "ratio_to_first": seconds / first,
                     "threads": threads})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", default="results/tiny/data/synth_feature", help="the synth_feature set")
    parser.add_argument("--split", default="results/tiny/splits/synth_feature/train.txt")
    parser.add_argument("--rois", type=int, nargs="+", default=[128, 64], help="RoIs per training image")
    parser.add_argument("--steps", type=int, default=20, help="timed steps per RoI count (median)")
    parser.add_argument("--repeats", type=int, default=7, help="timed repeats of each pooling")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--out", default="results/bench/pretrain_step.csv")
    args = parser.parse_args()
    if not Path(args.split).is_file():
        parser.error(f"{args.split}: no such split file; run `snakemake --cores 2` first (it writes the "
                     "tiny run's synth_feature set) or pass --root and --split")
    configure_torch(args.threads, 0)
    rows = pooling_rows(args.repeats, args.threads) + step_rows(args.root, args.split, args.rois,
                                                                args.steps, args.threads)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    for row in rows:
        print(f"{row['measure']:8s} {row['setting']:45s} {row['median_s'] * 1000:8.1f} ms "
              f"(CPU {row['median_cpu_s'] * 1000:.0f} ms)  x{row['ratio_to_first']:.2f}")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
