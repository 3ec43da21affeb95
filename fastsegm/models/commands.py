"""`fastsegm pretrain`: FEATURE-TASK pre-training of a preset (fastsegm.models.pretrain)."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    from fastsegm.cli_options import add_train_split, add_val_split, data_options, torch_options

    parser = subparsers.add_parser(
        "pretrain", parents=[data_options(), torch_options()],
        help="pre-train a Mask R-CNN preset on a FEATURE-TASK",
        description="Pre-train a preset (tiny_c4, r50_c4, r50_fpn, or a registered one) with "
                    "torchvision's Mask R-CNN losses on a dataset split; writes a 'pretrained' model "
                    "file, with a resumable checkpoint OUT.ckpt while it runs.")
    parser.add_argument("--preset", default="tiny_c4", help="preset name (default tiny_c4)")
    add_train_split(parser, "training split list (COCO-format datasets: one image file name a line)")
    add_val_split(parser, "optional validation split list: its mean losses are recorded")
    parser.add_argument("--out", required=True, help="output model file")
    parser.add_argument("--config", help="YAML file of PretrainConfig fields (and an optional "
                                         "'preset_options' mapping); the flags below override it")
    parser.add_argument("--iterations", type=int, help="optimizer steps")
    parser.add_argument("--epochs", type=float, help="epochs instead of --iterations")
    parser.add_argument("--batch-size", type=int, help="images per step")
    parser.add_argument("--lr", type=float, help="AdamW learning rate after the warm-up")
    parser.add_argument("--seed", type=int, help="seed (initialisation, order, flips, samplers)")
    parser.add_argument("--weights", help="initial weights: a model file or a torchvision state dict "
                                          "(r50_fpn: the COCO weights file when offline)")
    parser.add_argument("--no-resume", action="store_true", help="ignore an existing OUT.ckpt")
    parser.add_argument("--curve-csv", help="also write the learning curve (training loss windows and the "
                                            "validation losses of val_every) to this CSV")
    parser.set_defaults(func=run_pretrain)

    twin = subparsers.add_parser(
        "random-init", help="the randomly initialised twin of a pre-trained model file (the control)",
        description="Write a 'pretrained' model file of the same preset as --like with seeded random "
                    "weights: the control run that shows what the pre-trained features are worth.")
    twin.add_argument("--like", required=True, help="a pre-trained model file (fastsegm pretrain)")
    twin.add_argument("--seed", type=int, default=0, help="seed of the random weights (default 0)")
    twin.add_argument("--out", required=True, help="output model file")
    twin.set_defaults(func=run_random_init)

    imported = subparsers.add_parser(
        "import-weights", help="a weights file (e.g. torchvision's COCO Mask R-CNN) as a pre-trained model file",
        description="Build a preset, load a weights file into it (a fastsegm model file or a plain "
                    "torchvision state dict, e.g. maskrcnn_resnet50_fpn_coco-bf2d0c1e.pth) and write a "
                    "'pretrained' model file, without training: the FEATURE-TASK network of the paper.")
    imported.add_argument("--preset", required=True, help="preset name (e.g. r50_fpn)")
    imported.add_argument("--weights", required=True, help="weights file")
    imported.add_argument("--num-classes", type=int, default=None,
                          help="classes of the weights' FEATURE-TASK, background included (default: "
                               "read from the file; COCO: 91)")
    imported.add_argument("--out", required=True, help="output model file")
    imported.set_defaults(func=run_import_weights)


def read_config_file(path: str) -> tuple[dict, dict]:
    """(PretrainConfig fields, preset options) from a YAML file. Raises FileNotFoundError /
    ValueError naming the file."""
    from fastsegm.config_files import read_yaml_mapping

    values = read_yaml_mapping(path, "pretrain config")
    options = values.pop("preset_options", None) or {}
    if not isinstance(options, dict):
        raise ValueError(f"{path}: preset_options must be a mapping, got {type(options).__name__}")
    return values, options


def run_pretrain(args: argparse.Namespace) -> int:
    import logging

    from fastsegm.data import load_manifest, open_split
    from fastsegm.determinism import configure_torch
    from fastsegm.models.model_file import load_model_file
    from fastsegm.models.pretrain import PretrainConfig, losses_summary, pretrain
    from fastsegm.progress import wanted

    configure_torch(args.threads, args.seed)
    values, preset_options = read_config_file(args.config) if args.config else ({}, {})
    flags = {"iterations": args.iterations, "epochs": args.epochs, "batch_size": args.batch_size,
             "lr": args.lr, "seed": args.seed}
    values.update({k: v for k, v in flags.items() if v is not None})
    if args.iterations is not None and args.epochs is None:
        values["epochs"] = None  # an explicit step count wins over epochs from the file
    config = PretrainConfig.from_mapping(values, args.config or "pretrain flags")
    manifest = load_manifest(args.dataset)
    num_classes = max(manifest.classes) + 1
    progress = wanted(args)
    dataset = open_split(manifest, args.root, args.train_split, train=True, progress=progress)
    val = open_split(manifest, args.root, args.val_split, train=False, progress=progress) \
        if args.val_split else None
    out = pretrain(args.preset, dataset, num_classes, args.out, config, resume=not args.no_resume,
                   progress=progress, val_dataset=val, weights_path=args.weights,
                   preset_options=preset_options, classes=manifest.classes,
                   dataset_name=manifest.name, device=args.device)
    metadata = load_model_file(out).metadata
    logging.getLogger("fastsegm.pretrain").info(
        "wrote %s: %s, %d steps, %s, %.1f s of training", out, args.preset, metadata["iteration"],
        losses_summary(metadata["losses"]), metadata["train_seconds"])
    if args.curve_csv:
        from fastsegm.models.pretrain_curve import write_curve_csv

        write_curve_csv(args.curve_csv, metadata)
    return 0


def run_random_init(args: argparse.Namespace) -> int:
    from fastsegm.models.random_init import write_random_init

    write_random_init(args.like, args.out, seed=args.seed)
    return 0


def run_import_weights(args: argparse.Namespace) -> int:
    import logging

    from fastsegm.models.import_weights import import_weights

    out = import_weights(args.preset, args.weights, args.out, num_classes=args.num_classes)
    logging.getLogger("fastsegm.import_weights").info(
        "wrote %s: %s with the weights of %s, no training step", out, args.preset, args.weights)
    return 0
