"""`fastsegm predict`: a trained model (fine-tuned baseline or kernel heads) on a split -> COCO results."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "predict", help="predict a split with a trained model -> COCO results JSON",
        description="Run a 'finetuned' (Mask R-CNN baseline) or 'kernel_heads' (Ours, Serial, O-OS) "
                    "model file on every image of a split list and write COCO results JSON (boxes "
                    "[x, y, w, h], scores, RLE masks; image_id = 1-based split line) for "
                    "`fastsegm evaluate`.")
    parser.add_argument("--model", required=True, help="model file (fastsegm finetune / fastsegm train)")
    parser.add_argument("--dataset", required=True, help="manifest name (e.g. synth_ycbv) or path")
    parser.add_argument("--root", required=True, help="dataset folder")
    parser.add_argument("--split", required=True, help="split list file (e.g. test.txt)")
    parser.add_argument("--out", required=True, help="predictions JSON to write (atomically)")
    parser.add_argument("--pretrained", help="kernel heads only: the pre-trained model file they sit on, "
                                             "when their metadata does not name it")
    parser.add_argument("--batch-size", type=int, default=1, help="images per forward pass (default 1)")
    parser.add_argument("--device", help="torch device (default: cuda if available, else cpu)")
    parser.add_argument("--threads", type=int, help="torch CPU threads (default: torch's choice)")
    parser.set_defaults(func=run_predict)


def run_predict(args: argparse.Namespace) -> int:
    import json

    import torch

    from fastsegm.predict import predict_split

    if args.threads:
        torch.set_num_threads(args.threads)
    if args.batch_size < 1:
        raise ValueError(f"--batch-size must be >= 1, got {args.batch_size}")
    summary = predict_split(args.model, args.dataset, args.root, args.split, args.out,
                            device=args.device, progress=not getattr(args, "quiet", False),
                            pretrained=args.pretrained, batch_size=args.batch_size)
    print(json.dumps(summary))
    return 0
