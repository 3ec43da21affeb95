"""`fastsegm synth`: write the synthetic data sets of a scale (argparse only at import time)."""

from __future__ import annotations

import argparse

_NAMES = ("synth_feature", "synth_ycbv", "synth_ho3d")   # = generate.DATASETS, without importing numpy


def _names(text: str) -> list[str]:
    names = [part.strip() for part in text.split(",") if part.strip()]
    unknown = [name for name in names if name not in _NAMES]
    if unknown or not names:
        raise argparse.ArgumentTypeError(f"unknown data set(s) {unknown or text!r}; choose from {','.join(_NAMES)}")
    return names


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `synth` subcommand."""
    parser = subparsers.add_parser(
        "synth", help="write the synthetic FEATURE-TASK and TARGET-TASK data sets",
        description="Render the synthetic data sets (COCO feature task, BOP YCB-like, HO-3D-like) "
                    "of a scale into OUT/<name>/, deterministically for a seed.")
    parser.add_argument("--scale", default="tiny", choices=("micro", "tiny"),
                        help="micro: a handful of images (tests); tiny: hundreds (default)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--out", required=True, help="parent folder; each set goes to OUT/<name>/")
    parser.add_argument("--only", type=_names, default=None, metavar="NAMES",
                        help=f"comma-separated subset of {','.join(_NAMES)} (default: all)")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from fastsegm.data.synth.generate import write_synthetic
    from fastsegm.progress import wanted

    roots = write_synthetic(args.out, scale=args.scale, seed=args.seed, only=args.only, progress=wanted(args))
    for name, root in roots.items():
        print(f"{name}: {root}")
    return 0
