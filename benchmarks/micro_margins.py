"""Benchmark: the spread of the micro end-to-end margins (pre-trained minus random features).

tests/protocols/test_end_to_end.py asserts that each protocol scores a higher mAP50 on the
FEATURE-TASK-trained network than on its random twin. One pre-training run on one machine says
little about how wide that gap is elsewhere, so this script reruns the test's own pipeline (the
`build_micro` fixture body and `run_end_to_end`, imported from tests/protocols) for several
pre-training seeds and torch thread counts (another thread count orders floating-point sums
differently, as another CPU does) and scores every trained model on each evaluation split:

    test       the 6 keyframes the test scored on before issue 14
    test_val   the keyframes plus the 40 validation frames of the same test scenes (46 images)

Writes one row per seed x threads x protocol x network x split with the four mAPs to
results/bench/micro_margins.csv (rewritten after each seed x threads, so an interrupted run keeps
what it measured), and prints each margin.

    python benchmarks/micro_margins.py                          # seeds 0,1,2 x threads 1,2, ~8 min
    python benchmarks/micro_margins.py --seeds 0 --threads 1
"""

from __future__ import annotations

import os

# Idle OpenMP workers sleep instead of spinning: on a shared machine a spinning second thread
# slows every step many times over (set before torch is imported; numerics do not change).
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import argparse  # noqa: E402
import csv  # noqa: E402
import io  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
COLUMNS = ("seed", "threads", "protocol", "network", "split", "images",
           "mAP50_bbox", "mAP50_segm", "mAP70_bbox", "mAP70_segm")
#: Evaluation splits of the micro synth_ycbv set (test_val is written by `build_micro`).
EVAL_SPLITS = ("test", "test_val")


def _int_list(text: str) -> list[int]:
    try:
        values = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None
    if not values:
        raise argparse.ArgumentTypeError(f"expected at least one integer, got {text!r}")
    return values


def measure(seed: int, threads: int, base: Path) -> list[dict]:
    """Rows of COLUMNS for one pre-training seed at `threads` torch threads, built under `base`."""
    import torch

    from protocols.conftest import build_micro
    from protocols.test_end_to_end import run_end_to_end

    torch.set_num_threads(threads)
    micro = build_micro(base, seed=seed)
    splits = {name: micro.split("synth_ycbv", name) for name in EVAL_SPLITS}
    found = run_end_to_end(micro, base / "end_to_end", splits)
    rows = []
    for (network, protocol), result in sorted(found.items()):
        for split, metrics in result["metrics"].items():
            images = sum(1 for line in splits[split].read_text().splitlines() if line.strip())
            rows.append({"seed": seed, "threads": threads, "protocol": protocol, "network": network,
                         "split": split, "images": images,
                         **{key: round(float(metrics[key]), 3) for key in COLUMNS[6:]}})
    return rows


def margins(rows: list[dict]) -> list[dict]:
    """Per (seed, threads, protocol, split): pre-trained minus random mAP50 segm and bbox."""
    index = {(r["seed"], r["threads"], r["protocol"], r["split"], r["network"]): r for r in rows}
    out = []
    for (seed, threads, protocol, split, network), trained in sorted(index.items()):
        if network != "pretrained" or (seed, threads, protocol, split, "random") not in index:
            continue
        random = index[(seed, threads, protocol, split, "random")]
        out.append({"seed": seed, "threads": threads, "protocol": protocol, "split": split,
                    "segm": trained["mAP50_segm"] - random["mAP50_segm"],
                    "bbox": trained["mAP50_bbox"] - random["mAP50_bbox"],
                    "random_segm": random["mAP50_segm"], "random_bbox": random["mAP50_bbox"]})
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=_int_list, default=[0, 1, 2], help="pre-training seeds (default 0,1,2)")
    parser.add_argument("--threads", type=_int_list, default=[1, 2], help="torch thread counts (default 1,2)")
    parser.add_argument("--out", default=str(REPO / "results" / "bench" / "micro_margins.csv"))
    args = parser.parse_args(argv)
    if any(t < 1 for t in args.threads) or any(s < 0 for s in args.seeds):
        parser.error(f"--threads must be >= 1 and --seeds >= 0, got {args.threads} and {args.seeds}")
    sys.path.insert(0, str(REPO / "tests"))  # the test's own pipeline: `protocols` is tests/protocols
    from fastsegm.atomic import write_text

    rows = []
    for threads in args.threads:
        for seed in args.seeds:
            with tempfile.TemporaryDirectory(prefix=f"micro_margins_s{seed}_t{threads}_") as tmp:
                rows.extend(measure(seed, threads, Path(tmp)))
            text = io.StringIO()
            writer = csv.DictWriter(text, fieldnames=COLUMNS, lineterminator="\n")
            writer.writeheader()
            writer.writerows(rows)
            write_text(args.out, text.getvalue())
    print(f"{'seed':>4} {'thr':>3} {'protocol':<12} {'split':<9} {'d_segm50':>8} {'d_bbox50':>8} "
          f"{'rnd_segm':>8} {'rnd_bbox':>8}")
    for m in margins(rows):
        print(f"{m['seed']:>4} {m['threads']:>3} {m['protocol']:<12} {m['split']:<9} {m['segm']:8.2f} "
              f"{m['bbox']:8.2f} {m['random_segm']:8.2f} {m['random_bbox']:8.2f}")
    print(f"-> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
