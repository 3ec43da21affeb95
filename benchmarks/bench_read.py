"""Benchmark: reading 640 x 480 BOP samples with 5 visible instances each, one thread.

The fixture is a BOP scene written to a temporary folder: RGB PNGs that compress like camera
images (smooth shading, sensor noise, a few flat objects; about 0.6 MB each, as YCB-Video's), five
0/255 `mask_visib` PNGs per frame (ellipses, overlapping), scene_gt / scene_gt_info JSON. Timed:
a full pass over the split through `open_split(...)[i]` (PNG decode, masks, boxes), and the same
pass plus `Sample.to_torchvision()`. Target (issue 2): >= 40 images/s on one core. Wall-clock
images/s is the measure; images per CPU second (process time) is written beside it, since on a
shared machine the wall clock also counts the time other processes held the core.

    python benchmarks/bench_read.py                     # 60 frames, median of 3
    python benchmarks/bench_read.py --images 20 --repeats 1
"""

from __future__ import annotations

import os

# One thread for every numeric library, set before numpy / torch are imported.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import csv  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

COLUMNS = ("case", "repeat", "seconds", "cpu_seconds", "images", "images_per_s",
           "median_images_per_s", "cpu_images_per_s", "median_cpu_images_per_s", "target_images_per_s", "width", "height", "instances", "mean_png_kb", "cpu", "python")
TARGET = 40.0


def camera_like_image(rng: np.random.Generator, width: int, height: int) -> np.ndarray:
    """An RGB frame that PNG-compresses like a photograph (shading + noise + flat objects)."""
    yy, xx = np.mgrid[:height, :width].astype(np.float32)
    base = np.stack([80 + 90 * xx / width, 70 + 80 * yy / height,
                     60 + 40 * np.sin(xx / 37.0 + yy / 53.0)], axis=-1)
    for _ in range(6):
        x1, y1 = rng.integers(0, width - 120), rng.integers(0, height - 120)
        w, h = rng.integers(40, 120, size=2)
        base[y1:y1 + h, x1:x1 + w] = rng.uniform(20, 230, size=3)
    base += rng.normal(0, 6, size=base.shape)
    return np.clip(base, 0, 255).astype(np.uint8)


def ellipse_mask(rng: np.random.Generator, width: int, height: int) -> np.ndarray:
    yy, xx = np.mgrid[:height, :width]
    cx, cy = rng.uniform(80, width - 80), rng.uniform(80, height - 80)
    ax, ay = rng.uniform(25, 80, size=2)
    return ((xx - cx) / ax) ** 2 + ((yy - cy) / ay) ** 2 <= 1


def write_fixture(root: Path, n_images: int, instances: int, width: int, height: int,
                  seed: int) -> float:
    """A BOP `test/000048` scene of `n_images` frames; returns the mean RGB PNG size in KB."""
    from PIL import Image

    rng = np.random.default_rng(seed)
    scene = root / "test" / "000048"
    for sub in ("rgb", "mask_visib"):
        (scene / sub).mkdir(parents=True)
    gt, info, sizes = {}, {}, []
    for im in range(1, n_images + 1):
        path = scene / "rgb" / f"{im:06d}.png"
        Image.fromarray(camera_like_image(rng, width, height)).save(path)
        sizes.append(path.stat().st_size)
        gt[str(im)], info[str(im)] = [], []
        for index in range(instances):
            mask = ellipse_mask(rng, width, height)
            Image.fromarray(mask.astype(np.uint8) * 255).save(
                scene / "mask_visib" / f"{im:06d}_{index:06d}.png")
            rows, cols = np.flatnonzero(mask.any(1)), np.flatnonzero(mask.any(0))
            box = [int(cols[0]), int(rows[0]), int(cols[-1] - cols[0]), int(rows[-1] - rows[0])]
            gt[str(im)].append({"obj_id": index + 1, "cam_R_m2c": [1.0] * 9,
                                "cam_t_m2c": [0.0, 0.0, 800.0]})
            info[str(im)].append({"bbox_obj": box, "bbox_visib": box,
                                  "px_count_visib": int(mask.sum()), "visib_fract": 1.0})
    (scene / "scene_gt.json").write_text(json.dumps(gt))
    (scene / "scene_gt_info.json").write_text(json.dumps(info))
    (root / "test.txt").write_text("".join(f"000048 {im:06d}\n" for im in range(1, n_images + 1)))
    return statistics.mean(sizes) / 1024


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--images", type=int, default=60)
    parser.add_argument("--instances", type=int, default=5)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--repeats", type=int, default=3, help="passes per case; median reported")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="results/bench/read.csv", help="CSV of every pass")
    args = parser.parse_args(argv)

    import torch

    torch.set_num_threads(1)
    from fastsegm.atomic import atomic_open
    from fastsegm.data import open_split

    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_read_") as tmp:
        root = Path(tmp)
        started = time.perf_counter()
        mean_kb = write_fixture(root, args.images, args.instances, args.width, args.height,
                                args.seed)
        print(f"wrote {args.images} frames ({mean_kb:.0f} KB PNG each) in "
              f"{time.perf_counter() - started:.1f} s")
        for case, convert in (("read", False), ("read+to_torchvision", True)):
            rates, cpu_rates = [], []
            for repeat in range(args.repeats):
                # A fresh dataset per pass: annotation parsing is part of the cost.
                tic, cpu_tic = time.perf_counter(), time.process_time()
                dataset = open_split("ycbv", root, root / "test.txt")
                for index in range(len(dataset)):
                    sample = dataset[index]
                    assert len(sample.labels) == args.instances
                    if convert:
                        sample.to_torchvision()
                seconds = time.perf_counter() - tic
                cpu_seconds = time.process_time() - cpu_tic
                rates.append(len(dataset) / seconds)
                cpu_rates.append(len(dataset) / cpu_seconds)
                rows.append({"case": case, "repeat": repeat, "seconds": round(seconds, 4),
                             "cpu_seconds": round(cpu_seconds, 4), "images": len(dataset),
                             "images_per_s": round(rates[-1], 2),
                             "cpu_images_per_s": round(cpu_rates[-1], 2)})
                print(f"{case} pass {repeat}: {rates[-1]:.1f} images/s wall, "
                      f"{cpu_rates[-1]:.1f} per CPU second")
            median, cpu_median = statistics.median(rates), statistics.median(cpu_rates)
            for row in rows:
                if row["case"] == case:
                    row["median_images_per_s"] = round(median, 2)
                    row["median_cpu_images_per_s"] = round(cpu_median, 2)
            verdict = "meets" if median >= TARGET else "MISSES"
            print(f"{case}: median {median:.1f} images/s wall ({verdict} the {TARGET:.0f} target), "
                  f"{cpu_median:.1f} images per CPU second")
    for row in rows:
        row.update(target_images_per_s=TARGET, width=args.width, height=args.height,
                   instances=args.instances, mean_png_kb=round(mean_kb, 1),
                   cpu=platform.processor() or platform.machine(),
                   python=platform.python_version())
    with atomic_open(args.out, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
