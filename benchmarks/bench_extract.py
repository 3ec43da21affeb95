"""Benchmark: feature extraction (docs/method.md#sampling) against a like-for-like forward pass,
and cache size.

Timed, on the same network and the same in-memory images (5 instances each, 21 classes):
- `forward`: what inference of the frozen network costs on those images: transform, backbone,
  RPN in test mode (pre-NMS 1000, NMS 0.7, post-NMS 300), box head + predictor on all proposals
  plus the GT boxes, mask head + predictor on the GT boxes;
- `extract`: `extract_features` (the same pieces, plus anchor / RoI / pixel labelling and
  sampling, the F_d pass on the sampled RoIs only, and writing the float16 cache).
Target (issue 5): extraction overhead <= 25 % over `forward`. Wall-clock and CPU-seconds ratios
are both written (on a shared machine the wall clock also counts other processes).

Cache size, float16, paper settings (5 instances, 21 classes, n_B = 10, BS = 2000, 11320 images,
so k = 2 per image and classifier): rows per image counted with the package's own labelling code
(`sample_rpn` on the paper's anchors at 800 x 600 with 5 YCB-sized GT boxes) and the sampling
rules for F_d (an assumed number of proposals with IoU > 0.6 per GT, swept) and F_s; bytes per
row from the cache schema measured on the tiny preset. Target: <= 0.5 MB per image for C4
(F_r 1024, F_d 2048, F_s 14 x 14 x 256); the FPN figure (256 / 1024 / 28 x 28 x 256) beside it.
The tiny preset's measured bytes per image at the same quota k = 2 are written too.

    python benchmarks/bench_extract.py                       # tiny_c4, 24 images, median of 3
    python benchmarks/bench_extract.py --preset r50_fpn --images 3 --repeats 1 --size 480 640
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

from fastsegm.data.sample import Sample, boxes_from_masks  # noqa: E402
from fastsegm.features.anchors import anchor_layout, sample_rpn  # noqa: E402
from fastsegm.features.extract import extract_features, negative_quota  # noqa: E402
from fastsegm.features.network_pass import NetworkPass, frozen, proposal_settings  # noqa: E402
from fastsegm.features.sampling import floor_fraction, generator_for  # noqa: E402

COLUMNS = ("measure", "setting", "value", "unit", "target", "note")
PAPER = {"instances": 5, "classes": 21, "n_B": 10, "BS": 2000, "num_images": 11320}
DIMS = {"C4": {"rpn": 1024, "detection": 2048, "segmentation": 256, "s": 14},
        "FPN": {"rpn": 256, "detection": 1024, "segmentation": 256, "s": 28}}


def synthetic_samples(n: int, height: int, width: int, seed: int) -> list[Sample]:
    """Noise images with 5 rectangles / ellipses of random classes out of 21."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:height, :width]
    samples = []
    for i in range(n):
        image = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
        masks = np.zeros((PAPER["instances"], height, width), dtype=np.uint8)
        for g in range(PAPER["instances"]):
            h, w = rng.integers(height // 8, height // 2), rng.integers(width // 8, width // 2)
            cy, cx = rng.integers(h // 2, height - h // 2), rng.integers(w // 2, width - w // 2)
            masks[g] = ((yy - cy) / (h / 2)) ** 2 + ((xx - cx) / (w / 2)) ** 2 <= 1
            image[masks[g] > 0] = rng.integers(0, 256, 3)
        labels = rng.choice(np.arange(1, PAPER["classes"] + 1), PAPER["instances"], replace=False)
        samples.append(Sample(image, boxes_from_masks(masks), labels.astype(np.int64), masks, i + 1,
                              f"synthetic/{i:04d}", f"synthetic/{i:04d}.png"))
    return samples


def like_for_like_forward(model, taps, samples, box_rois: int | None = None) -> None:
    """The frozen network's inference work on the images (see the module docstring).

    box_rois: run the box head on only this many RoIs per image (the GT boxes and the first
    proposals): the network work extraction cannot avoid, to isolate the sampling's own cost.
    """
    npass = NetworkPass(model, taps)
    heads = model.roi_heads
    with frozen(model), proposal_settings(model.rpn, 1000, 300, 0.7):
        for sample in samples:
            image, target = sample.to_torchvision()
            image_list, gt = npass.prepare([image], [target["boxes"]])
            features = npass.backbone(image_list)
            proposals, _ = model.rpn(image_list, features)
            rois = torch.cat([gt[0], proposals[0]])
            rois = [rois if box_rois is None else rois[:box_rois]]
            heads.box_predictor(heads.box_head(heads.box_roi_pool(features, rois, image_list.image_sizes)))
            heads.mask_predictor(heads.mask_head(heads.mask_roi_pool(features, gt, image_list.image_sizes)))
        if npass.device.type == "cuda":
            torch.cuda.synchronize(npass.device)


def timed(function):
    """(wall seconds, process CPU seconds, result) of function()."""
    wall, cpu = time.perf_counter(), time.process_time()
    result = function()
    return time.perf_counter() - wall, time.process_time() - cpu, result


def paper_rpn_rows(kind: str, images: int, seed: int) -> dict[str, float]:
    """Mean F_r rows per image at paper geometry (800 x 600, padded 800 x 608), k = 2."""
    from torchvision.models.detection.anchor_utils import AnchorGenerator
    from torchvision.models.detection.image_list import ImageList

    if kind == "C4":
        generator = AnchorGenerator(((32, 64, 128, 256, 512),), ((0.5, 1.0, 2.0),))
        grids = [(38, 50)]
    else:
        generator = AnchorGenerator(((32,), (64,), (128,), (256,), (512,)), ((0.5, 1.0, 2.0),) * 5)
        grids = [(152, 200), (76, 100), (38, 50), (19, 25), (10, 13)]
    maps = [torch.zeros(1, 1, h, w) for h, w in grids]
    anchors = generator(ImageList(torch.zeros(1, 3, 608, 800), [(600, 800)]), maps)[0]
    types, locations = anchor_layout(generator.num_anchors_per_location(), grids)
    quota = negative_quota(PAPER["n_B"], PAPER["BS"], PAPER["num_images"])
    rng = np.random.default_rng(seed)
    totals = {"rows": 0, "pos": 0, "neg": 0}
    for i in range(images):
        # YCB-Video objects at 800 x 600: about 50-250 px a side.
        w, h = rng.uniform(50, 250, (2, PAPER["instances"]))
        x, y = rng.uniform(0, 800 - w), rng.uniform(0, 600 - h)
        gt = torch.tensor(np.stack([x, y, x + w, y + h], 1), dtype=torch.float32)
        chosen = sample_rpn(anchors, types, locations, (600, 800), gt, quota, generator_for(seed, i))
        totals["rows"] += chosen.locations.numel()
        totals["pos"] += chosen.pos_row.numel()
        totals["neg"] += chosen.neg_row.numel()
    return {k: v / images for k, v in totals.items()}


def row_bytes(tensors: dict[str, dict], part: str, table: str, feature_dim: int) -> float:
    """Bytes of one row of `part`'s table (rows = feature rows, pos, neg, buffer) in the schema."""
    sizes = {"float16": 2, "float32": 4, "int32": 4, "int64": 8, "bool": 1}
    total = 0
    for name, entry in tensors.items():
        owner, field = name.split(".", 1)
        field_table = field.split("_", 1)[0] if field.split("_", 1)[0] in ("pos", "neg", "buffer", "reg") else "rows"
        if owner != part or field_table != table:
            continue
        per_row = feature_dim if field == "features" else math.prod(entry["shape"][1:])
        total += (2 if field == "features" else sizes[entry["dtype"]]) * per_row
    return total


def paper_cache_bytes(tensors: dict[str, dict], kind: str, det_pos_per_instance: float,
                      rpn: dict[str, float], mask_fill: float = 0.7) -> dict[str, float]:
    """Bytes per image in float16 at paper settings, per part and total."""
    dims, k = DIMS[kind], negative_quota(PAPER["n_B"], PAPER["BS"], PAPER["num_images"])
    n, present = PAPER["instances"], min(PAPER["instances"], PAPER["classes"])
    det_pos = det_pos_per_instance * n
    det = {"rows": det_pos + present * k + k, "pos": det_pos, "neg": present * k, "buffer": k}
    pixels = dims["s"] ** 2
    positive = int(floor_fraction(torch.tensor([int(mask_fill * pixels)]), 0.3))
    negative = int(floor_fraction(torch.tensor([pixels - int(mask_fill * pixels)]), 0.3))
    seg = {"rows": n * (positive + negative)}
    out = {}
    for part, counts in (("rpn", rpn), ("detection", det), ("segmentation", seg)):
        out[part] = sum(counts.get(table, 0) * row_bytes(tensors, part, table, dims[part])
                        for table in ("rows", "pos", "neg", "buffer"))
    out["image"] = row_bytes(tensors, "image", "rows", 0) + n * row_bytes(tensors, "gt", "rows", 0)
    out["total"] = sum(out.values())
    return out


def build_model(args):
    from fastsegm.models.presets import build_preset, load_pretrained

    torch.manual_seed(args.seed)
    if args.model:
        model, taps, _ = load_pretrained(args.model)
    else:
        options = {"weights": None} if args.preset.startswith("r50") else {}
        model, taps = build_preset(args.preset, num_classes=PAPER["classes"] + 1, **options)
    return model.to(args.device), taps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="tiny_c4")
    parser.add_argument("--model", default=None, help="a pre-trained model file instead of a random preset")
    parser.add_argument("--images", type=int, default=24)
    parser.add_argument("--size", type=int, nargs=2, default=(120, 160), metavar=("H", "W"))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="results/bench/extract.csv")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    model, taps = build_model(args)
    samples = synthetic_samples(args.images, *args.size, seed=args.seed)
    forward, extract, phase = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        like_for_like_forward(model, taps, samples[:2])  # warm-up (allocator, lazy inits)
        for repeat in range(args.repeats):
            forward.append(timed(lambda: like_for_like_forward(model, taps, samples)))
            # BS chosen so that the quota is the paper's k = 2 per image and classifier.
            extract.append(timed(lambda: extract_features(
                model, taps, samples, Path(tmp) / f"cache{repeat}", n_B_max=1, BS=2 * len(samples),
                seed=repeat, shard_size=len(samples), progress=False)))
            phase.append(extract[-1][2].timing["seconds"])
    manifest = extract[-1][2]
    sampled_rois = max(1, round(manifest.rows("detection.features") / len(samples)))
    reduced = [timed(lambda: like_for_like_forward(model, taps, samples, sampled_rois))
               for _ in range(args.repeats)]
    rw = statistics.median(t[0] for t in reduced)
    setting = f"{args.model or args.preset} {args.size[1]}x{args.size[0]} {args.images} img {args.device} x{args.threads}"
    fw, fc = statistics.median(t[0] for t in forward), statistics.median(t[1] for t in forward)
    ew, ec = statistics.median(t[0] for t in extract), statistics.median(t[1] for t in extract)
    pw = statistics.median(phase)
    rows = [("forward_fps", setting, args.images / fw, "img/s", "", "like-for-like forward, median wall"),
            ("extract_fps", setting, args.images / pw, "img/s", "",
             "extraction phase of the manifest (read, forward, sampling, cache write)"),
            ("extract_overhead_wall", setting, pw / fw - 1, "fraction", 0.25, "extraction phase / forward - 1"),
            ("sampling_overhead_wall", setting, pw / rw - 1, "fraction", "",
             f"extraction phase / forward with the box head on {sampled_rois} RoIs per image (as "
             "extraction) - 1: labelling, sampling and cache writing alone"),
            ("extract_call_overhead_wall", setting, ew / fw - 1, "fraction", "",
             "whole call: + model fingerprint, provenance, manifest checks"),
            ("extract_call_overhead_cpu", setting, ec / fc - 1, "fraction", "", "process CPU seconds, whole call"),
            ("measured_cache_mb_per_image", setting, manifest.bytes_per_image / 1e6, "MB", "",
             "float16, k = 2, this preset's dims (random weights unless --model)")]
    for kind in ("C4", "FPN"):
        rpn = paper_rpn_rows(kind, images=20, seed=args.seed)
        rows.append((f"paper_{kind}_rpn_rows_per_image", "800x600, 5 GT, k=2", rpn["rows"], "rows", "",
                     f"{rpn['pos']:.1f} positives, {rpn['neg']:.1f} negatives (counted with sample_rpn)"))
        for det_pos in (5, 10, 20):
            size = paper_cache_bytes(manifest.tensors, kind, det_pos, rpn)
            note = (f"{det_pos} F_d positives per GT (assumed); rpn {size['rpn'] / 1e6:.3f} det "
                    f"{size['detection'] / 1e6:.3f} segm {size['segmentation'] / 1e6:.3f} MB")
            rows.append((f"paper_{kind}_cache_mb_per_image", f"det_pos_per_gt={det_pos}",
                         size["total"] / 1e6, "MB", 0.5 if kind == "C4" else "", note))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(COLUMNS)
        writer.writerows(rows)
    for row in rows:
        print(f"{row[0]:34s} {row[2]:10.4g} {row[3]:9s} {row[1]:40s} {row[5]}")
    print(f"written: {out}")


if __name__ == "__main__":
    main()
