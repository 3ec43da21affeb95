"""`fastsegm finetune`: a Mask R-CNN baseline (full, output layers, store features) on a TARGET-TASK."""

from __future__ import annotations

import argparse


def parse_budgets(text: str) -> list[float]:
    """'5,10,20' -> [5.0, 10.0, 20.0]. Raises argparse.ArgumentTypeError for a bad list."""
    try:
        values = [float(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated seconds, got {text!r}") from None
    if not values or any(not v > 0 for v in values):
        raise argparse.ArgumentTypeError(f"time budgets must be positive seconds, got {text!r}")
    return values


def register(subparsers: argparse._SubParsersAction) -> None:
    from fastsegm.cli_options import add_train_split, add_val_split, data_options, torch_options

    parser = subparsers.add_parser(
        "finetune", parents=[data_options(), torch_options()],
        help="fine-tune a Mask R-CNN baseline (full / output_layers / store_features)",
        description="Fine-tune a pre-trained preset on a TARGET-TASK split as one of the paper's "
                    "Mask R-CNN baselines (docs/method.md#baselines). Writes OUT/model.pt (the "
                    "epoch with the best validation mAP50 segm, or the last budget's model), OUT/budget_{b}s.pt per time "
                    "budget, optionally OUT/one_epoch.pt, OUT/epochs.csv, OUT/timing.csv, RunMeta "
                    "JSON files beside the models and, last, OUT/models.json (the index `fastsegm predict "
                    "--models` reads); OUT/checkpoint.pt while it runs (resumed when present).")
    parser.add_argument("--baseline", required=True, choices=("full", "output_layers", "store_features"))
    parser.add_argument("--model", required=True, help="pre-trained model file (fastsegm pretrain)")
    add_train_split(parser, "training split list (its order is the stream order)", old=("--train",))
    add_val_split(parser, "validation split list: selects the epoch (not used with --time-budget)",
                  old=("--val",))
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--config", help="YAML of finetune settings (the workflow writes results/RUN/DATASET/METHOD/settings.yaml); "
                                         "the flags below override it")
    parser.add_argument("--epochs", type=int, help="maximum epochs (default: the config's for this dataset)")
    parser.add_argument("--lr", type=float, help="learning rate after the warm-up")
    parser.add_argument("--time-budget", type=parse_budgets, metavar="S1,S2,...",
                        help="seconds of training clock at which the model is saved; training stops "
                             "at the last one")
    parser.add_argument("--no-shuffle", action="store_true", help="images in stream (split) order")
    parser.add_argument("--one-epoch-snapshot", action="store_true",
                        help="also save the model after epoch 1 as OUT/one_epoch.pt (RunMeta variant "
                             "one_epoch): the shuffling ablation's 1-epoch run without training it again")
    parser.add_argument("--seed", type=int, help="seed (default: the trial index)")
    parser.add_argument("--trial", type=int, default=0, help="0-based trial index (default 0)")
    parser.add_argument("--run", help="run name recorded in the metadata (e.g. tiny)")
    parser.add_argument("--variant", help="RunMeta variant label (e.g. one_epoch for the ablation)")
    parser.add_argument("--method", metavar="NAME",
                        help="RunMeta.method: the method's name in the workflow's methods table "
                             "(default: the baseline's name)")
    parser.add_argument("--store-dir", help="store_features: keep the maps in this folder, not in memory")
    parser.add_argument("--no-resume", action="store_true", help="ignore an existing OUT/checkpoint.pt")
    parser.set_defaults(func=run_finetune)


def run_finetune(args: argparse.Namespace) -> int:
    import json
    import logging

    from fastsegm.baselines.finetune import finetune
    from fastsegm.baselines.schedule import read_config_file, resolve_config
    from fastsegm.baselines.validation import SplitValidator
    from fastsegm.data import load_manifest, open_split
    from fastsegm.determinism import configure_torch
    from fastsegm.progress import wanted
    from fastsegm.provenance import RunMeta

    if args.trial < 0:
        raise ValueError(f"--trial must be >= 0, got {args.trial}")
    configure_torch(args.threads, args.seed if args.seed is not None else args.trial)
    manifest = load_manifest(args.dataset)
    values = read_config_file(args.config) if args.config else {}
    config, _extras = resolve_config(values, manifest.name, args.baseline, args.config or "finetune flags",
                                     epochs=args.epochs, lr=args.lr)
    progress = wanted(args)
    train = open_split(manifest, args.root, args.train_split, train=True, progress=progress)
    validator = None
    if args.val_split and not args.time_budget:
        validator = SplitValidator(open_split(manifest, args.root, args.val_split, train=False, progress=progress))
    elif args.val_split:
        logging.getLogger(__name__).info("--val-split ignored: a time-budget run does not select epochs")
    seed = args.seed if args.seed is not None else args.trial
    meta = RunMeta(run=args.run, dataset=manifest.name, variant=args.variant, trial=args.trial)
    result = finetune(args.baseline, args.model, train, args.out, max(manifest.classes) + 1,
                      validator=validator, config=config, budgets=args.time_budget,
                      shuffle=not args.no_shuffle, seed=seed, meta=meta, classes=manifest.classes,
                      resume=not args.no_resume, progress=progress, device=args.device,
                      store_directory=args.store_dir, one_epoch_snapshot=args.one_epoch_snapshot,
                      method=args.method)
    print(json.dumps({"model": str(result.model_path), "epoch": result.selected_epoch,
                      "train_seconds": round(result.train_seconds, 3),
                      "store_seconds": None if result.state.store_seconds is None
                      else round(result.state.store_seconds, 3),
                      "budgets": {str(b): str(p) for b, p in result.budget_paths.items()}}))
    return 0
