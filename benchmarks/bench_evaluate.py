"""Benchmark: `fastsegm.evaluation.evaluate` on a YCB-Video-sized synthetic test set, one thread.

The set has the size of the YCB-Video keyframe test split: 2949 images of 640 x 480, about 5
ground-truth objects (distinct classes of 21) and 100 detections per image, every instance with a
full-image mask as compressed RLE. Objects are random ellipse polygons; each object gets a few
jittered detections of its class (true positives and duplicates), the rest are strays of random
classes, some on top of objects. Target (issue 4): under 60 s on one core. `evaluate` is timed
from the JSON files (parsing included), with and without the pycocotools cross-check, with the
default bootstrap intervals (1000 resamples) and without them, and under the authors' AP
convention; the CSV holds wall-clock and process CPU seconds (on a shared machine the CPU time is
the one-core figure).

    python benchmarks/bench_evaluate.py                      # full size, median of 3
    python benchmarks/bench_evaluate.py --repeats 1 --images 300
    python benchmarks/bench_evaluate.py --images 90 --classes 10   # the tiny scale's test split
"""

from __future__ import annotations

import os

# One thread for every numeric library, set before numpy is imported.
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

COLUMNS = ("case", "repeat", "seconds", "cpu_seconds", "ap_convention", "bootstrap", "coco", "num_images", "num_gt",
           "num_detections", "height", "width", "cpu", "python")


def ellipse(cx: float, cy: float, ax: float, ay: float, angle: float, n: int = 24) -> list[float]:
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    x = cx + ax * np.cos(t) * np.cos(angle) - ay * np.sin(t) * np.sin(angle)
    y = cy + ax * np.cos(t) * np.sin(angle) + ay * np.sin(t) * np.cos(angle)
    return np.stack([x, y], axis=1).ravel().tolist()


def build_test_set(n_images: int, gt_per_image: int, dets_per_image: int, n_classes: int,
                   height: int, width: int, seed: int) -> tuple[dict, list]:
    """Synthetic COCO ground truth and results of the given size (see the module docstring)."""
    from pycocotools import mask as mask_utils

    rng = np.random.default_rng(seed)
    images, annotations, results = [], [], []
    for image_id in range(1, n_images + 1):
        images.append({"id": image_id, "file_name": f"{image_id:06d}.png", "height": height,
                       "width": width})
        classes = rng.choice(np.arange(1, n_classes + 1), size=gt_per_image, replace=False)
        objects = [(float(rng.uniform(80, width - 80)), float(rng.uniform(80, height - 80)),
                    float(rng.uniform(20, 70)), float(rng.uniform(20, 70)),
                    float(rng.uniform(0, np.pi))) for _ in classes]
        polygons, labels, scores = [], [], []
        for (cx, cy, ax, ay, angle), label in zip(objects, classes):
            for _ in range(3):   # a hit and duplicates, of varying quality
                s = rng.uniform(0.85, 1.15, size=2)
                polygons.append(ellipse(cx + rng.normal(0, 4), cy + rng.normal(0, 4), ax * s[0],
                                        ay * s[1], angle + rng.normal(0, 0.1)))
                labels.append(int(label))
                scores.append(float(rng.beta(5, 2)))
        while len(polygons) < dets_per_image:
            if rng.random() < 0.3:   # a stray on top of an object, often of the wrong class
                cx, cy, ax, ay, angle = objects[rng.integers(len(objects))]
                cx, cy = cx + rng.normal(0, 15), cy + rng.normal(0, 15)
            else:
                cx, cy = rng.uniform(40, width - 40), rng.uniform(40, height - 40)
                ax, ay, angle = rng.uniform(10, 60), rng.uniform(10, 60), rng.uniform(0, np.pi)
            polygons.append(ellipse(cx, cy, ax, ay, angle))
            labels.append(int(rng.integers(1, n_classes + 1)))
            scores.append(float(rng.beta(2, 5)))
        gt_rles = mask_utils.frPyObjects([ellipse(*o) for o in objects], height, width)
        det_rles = mask_utils.frPyObjects(polygons, height, width)
        for rle, box, label in zip(gt_rles, mask_utils.toBbox(gt_rles).tolist(), classes):
            annotations.append({"id": len(annotations) + 1, "image_id": image_id,
                                "category_id": int(label), "bbox": box, "iscrowd": 0,
                                "area": float(mask_utils.area(rle)),
                                "segmentation": {"size": rle["size"], "counts": rle["counts"].decode()}})
        det_boxes = mask_utils.toBbox(det_rles) + rng.normal(0, 1.0, size=(len(det_rles), 4))
        det_boxes[:, 2:] = np.maximum(det_boxes[:, 2:], 1.0)
        for rle, box, label, score in zip(det_rles, det_boxes.tolist(), labels, scores):
            results.append({"image_id": image_id, "category_id": label, "bbox": box, "score": score,
                            "segmentation": {"size": rle["size"], "counts": rle["counts"].decode()}})
    gt = {"images": images, "annotations": annotations,
          "categories": [{"id": c, "name": f"class_{c:02d}"} for c in range(1, n_classes + 1)]}
    return gt, results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--images", type=int, default=2949)
    parser.add_argument("--gt-per-image", type=int, default=5)
    parser.add_argument("--dets-per-image", type=int, default=100)
    parser.add_argument("--classes", type=int, default=21)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--repeats", type=int, default=3, help="runs per case; the median is reported")
    parser.add_argument("--no-coco", action="store_true", help="time only without the cross-check")
    parser.add_argument("--bootstrap", type=int, default=1000, help="resamples of the cases with intervals")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="results/bench/evaluate.csv", help="CSV of every run")
    args = parser.parse_args(argv)

    from fastsegm.atomic import atomic_open
    from fastsegm.evaluation import evaluate

    started = time.perf_counter()
    gt, results = build_test_set(args.images, args.gt_per_image, args.dets_per_image, args.classes,
                                 args.height, args.width, args.seed)
    print(f"built {len(gt['images'])} images, {len(gt['annotations'])} GT, {len(results)} "
          f"detections in {time.perf_counter() - started:.1f} s")
    # (case, coco, bootstrap resamples, AP convention): evaluate's defaults are devkit with intervals.
    cases = [("without_coco_no_bootstrap", False, 0, "devkit"), ("without_coco", False, args.bootstrap, "devkit"),
             ("authors_without_coco", False, args.bootstrap, "authors")]
    cases += [] if args.no_coco else [("with_coco", True, args.bootstrap, "devkit")]
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_evaluate_") as tmp:
        gt_path, pred_path = Path(tmp) / "gt.json", Path(tmp) / "pred.json"
        gt_path.write_text(json.dumps(gt))
        pred_path.write_text(json.dumps(results))
        del gt, results
        for case, coco, bootstrap, convention in cases:
            times, cpu_times = [], []
            for repeat in range(args.repeats):
                tic, cpu_tic = time.perf_counter(), time.process_time()
                metrics = evaluate(gt_path, pred_path, coco=coco, progress=False, bootstrap=bootstrap,
                                   ap_convention=convention)
                times.append(time.perf_counter() - tic)
                cpu_times.append(time.process_time() - cpu_tic)
                rows.append({"case": case, "repeat": repeat, "seconds": round(times[-1], 3),
                             "cpu_seconds": round(cpu_times[-1], 3), "ap_convention": convention,
                             "bootstrap": bootstrap, "coco": coco,
                             "num_images": metrics["num_images"], "num_gt": metrics["num_gt"],
                             "num_detections": metrics["num_detections"], "height": args.height,
                             "width": args.width, "cpu": platform.processor() or platform.machine(),
                             "python": platform.python_version()})
                print(f"{case} run {repeat}: {times[-1]:.1f} s wall, {cpu_times[-1]:.1f} s CPU  "
                      f"(mAP50 bbox {metrics['mAP50_bbox']:.1f}, segm {metrics['mAP50_segm']:.1f})")
            print(f"{case}: median {statistics.median(times):.1f} s wall, "
                  f"{statistics.median(cpu_times):.1f} s CPU over {len(times)} run(s)")
    with atomic_open(args.out, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
