"""`fastsegm train` (a protocol over an n_B sweep) and `fastsegm tune` (a head's parameters on val)."""

from __future__ import annotations

import argparse


def _float_list(text: str) -> list[float]:
    try:
        values = [float(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not values:
        raise argparse.ArgumentTypeError(f"expected at least one number, got {text!r}")
    return values


def _grid_value(text: str) -> "int | float | str":
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def grid_entry(text: str) -> tuple[str, list]:
    """'top_k=5,10' -> ("top_k", [5, 10]): integers, then numbers, else strings."""
    name, sep, values = text.partition("=")
    parsed = [_grid_value(part.strip()) for part in values.split(",") if part.strip()]
    if not sep or not name.strip() or not parsed:
        raise argparse.ArgumentTypeError(f"expected NAME=V1,V2,..., got {text!r}")
    return name.strip(), parsed


def _add_common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--protocol", required=True,
                        help="registered protocol: ours, ours_serial, oos (or a team's own)")
    parser.add_argument("--model", required=True, help="pre-trained model file (fastsegm pretrain)")
    parser.add_argument("--config", action="append", default=[], metavar="YAML",
                        help="method config (the workflow writes results/RUN/DATASET/METHOD/settings.yaml); repeat to merge, later "
                             "files win (e.g. the best.yaml of `fastsegm tune`); none: the built-in defaults "
                             "of docs/method.md#hyper-parameters")
    parser.add_argument("--seed", type=int, required=True, help="the trial's seed")


def register(subparsers: argparse._SubParsersAction) -> None:
    from fastsegm.cli_options import (add_n_b, add_train_split, add_val_split, add_workers, data_options,
                                      positive_int, torch_options)

    train = subparsers.add_parser(
        "train", parents=[data_options(), torch_options()],
        help="train the on-line modules of a protocol over an n_B sweep",
        description="One trial of a protocol (docs/method.md#protocols): the feature pass at the "
                    "largest n_B (re-sampled for the others), the on-line modules per n_B -> OUT/model_nB{n}.pt "
                    "(kind kernel_heads), OUT/timing.csv and, last, OUT/models.json (the index `fastsegm "
                    "predict --models` reads); caches under OUT/cache (reused when complete).")
    _add_common(train)
    add_train_split(train, "training split file (train.txt)")
    train.add_argument("--trial", type=int, required=True, help="0-based trial index")
    add_n_b(train, "the n_B sweep, e.g. 2,5,10 (default: the config's n_B)", sweep=True)
    train.add_argument("--out", required=True, help="output folder")
    train.add_argument("--no-stage2-shuffle", action="store_true",
                       help="negatives in stream order (the shuffling ablation; RunMeta.variant no_shuffle "
                            "unless --variant names it)")
    train.add_argument("--run", help="RunMeta.run: the scale name (micro, tiny, paper)")
    train.add_argument("--method", metavar="NAME",
                       help="RunMeta.method: the method's name in the workflow's methods table "
                            "(default: the protocol's name)")
    train.add_argument("--head", metavar="NAME",
                       help="registered classifier head of every module, e.g. falkon or ridge "
                            "(docs/heads.md#built-in-heads; default: the config's, falkon unless it says "
                            "otherwise); RunMeta.head records it")
    train.add_argument("--variant", metavar="LABEL",
                       help="RunMeta.variant label (default: none, or no_shuffle with --no-stage2-shuffle)")
    train.add_argument("--cache", help="root of the feature caches (default OUT/cache); a pass's cache is "
                                        "CACHE/<phase>_<modules> (e.g. extraction_rpn-detection-segmentation, "
                                        "as `fastsegm extract --out` may have written it)")
    add_workers(train)
    train.set_defaults(func=run_train)

    tune = subparsers.add_parser(
        "tune", parents=[data_options(), torch_options()],
        help="cross-validate a head's parameters per module on the validation split",
        description="Fit on the training features, score VOC07 mAP on the validation split, one module "
                    "at a time over a grid: FALKON's sigma x lambda, and/or any parameters of the modules' "
                    "head (--grid, docs/heads.md#tuning-a-head); writes OUT/tune.csv and OUT/best.yaml (a "
                    "method config fragment for `fastsegm train --config`).")
    _add_common(tune)
    add_train_split(tune, "training split file", old=())
    add_val_split(tune, "validation split file: the grid is scored on it", required=True)
    add_n_b(tune, "the one n_B to tune at (default: the config's benchmark_n_B)", sweep=False)
    tune.add_argument("--sigma", type=_float_list, metavar="S,S,...", help="FALKON's sigma grid")
    tune.add_argument("--lambda", dest="lambdas", type=_float_list, metavar="L,L,...",
                      help="FALKON's lambda grid")
    tune.add_argument("--grid", type=grid_entry, nargs="+", action="extend", default=[], metavar="NAME=V,V",
                      help="more grid parameters of the modules' head, e.g. --grid top_k=5,10 "
                           "temperature=0.05,0.1 for memory_bank (`fastsegm heads` lists each head's); "
                           "the grid is the product of all the given parameters")
    tune.add_argument("--head", metavar="NAME",
                      help="registered classifier head of every module (default: the config's)")
    tune.add_argument("--modules", help="comma-separated modules to tune (default: all the protocol fits)")
    tune.add_argument("--val-images", type=positive_int, metavar="N",
                      help="score the grid on N images evenly spaced over the validation split (default: all)")
    tune.add_argument("--out", required=True, help="output folder")
    tune.add_argument("--method", metavar="NAME",
                      help="the method's name in the workflow's methods table, recorded in tune.csv "
                           "(default: the protocol's name)")
    add_workers(tune)
    tune.set_defaults(func=run_tune)


def _setup(args: argparse.Namespace) -> bool:
    from fastsegm.determinism import configure_torch
    from fastsegm.progress import wanted

    configure_torch(args.threads, args.seed)
    return wanted(args)


def run_train(args: argparse.Namespace) -> int:
    from fastsegm.protocols.train import train_protocol

    progress = _setup(args)
    paths = train_protocol(args.protocol, args.model, args.dataset, args.root, args.train_split, args.config or None,
                           args.trial, args.seed, args.n_b, args.out, shuffle=not args.no_stage2_shuffle,
                           run=args.run, device=args.device, progress=progress, cache_dir=args.cache,
                           method=args.method, head=args.head, variant=args.variant, workers=args.workers)
    for path in paths:
        print(path)
    return 0


def run_tune(args: argparse.Namespace) -> int:
    import json

    from fastsegm.protocols.tune import tune_protocol

    progress = _setup(args)
    modules = [m.strip() for m in args.modules.split(",") if m.strip()] if args.modules else None
    result = tune_protocol(args.protocol, args.model, args.dataset, args.root, args.train_split, args.val_split,
                           args.config or None, args.seed, args.n_b, args.sigma, args.lambdas, args.out,
                           modules=modules, device=args.device, progress=progress, method=args.method,
                           grid=dict(args.grid), head=args.head, workers=args.workers, val_images=args.val_images)
    print(json.dumps(result["best"]))
    return 0
