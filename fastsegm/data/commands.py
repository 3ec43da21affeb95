"""`fastsegm splits`, `fastsegm validate`, `fastsegm export-gt`: thin shells over fastsegm.data."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    from fastsegm.cli_options import add_split, add_val_split, data_options

    splits = subparsers.add_parser(
        "splits", parents=[data_options()],
        help="write train.txt / val.txt / test.txt of a dataset (lists files only)",
        description="Write the split lists of a dataset following its manifest's split rules "
                    "(docs/data_formats.md#split-rules).")
    splits.add_argument("--keyframes", help="YCB-Video keyframe list (default: <root>/keyframe.txt "
                                            "or <root>/image_sets/keyframe.txt)")
    add_val_split(splits, "validation list to use instead of the manifest's rule", old=("--val-list",))
    splits.add_argument("--out", required=True, help="output folder")
    splits.set_defaults(func=run_splits)

    validate = subparsers.add_parser(
        "validate", parents=[data_options()],
        help="report every problem of a dataset folder (exit 1 if any)",
        description="Read every frame of a dataset folder and print every problem found "
                    "(docs/data_formats.md#bad-data). Exit code 1 when it finds any.")
    validate.add_argument("--keyframes", help="YCB-Video keyframe list (as for `splits`)")
    validate.set_defaults(func=run_validate)

    export = subparsers.add_parser(
        "export-gt", parents=[data_options()],
        help="write the ground truth of a split as COCO instances JSON",
        description="image_id = line number in the split file, file_name = the line, "
                    "category_id = the manifest's class id.")
    add_split(export, "split list file")
    export.add_argument("--out", required=True, help="output COCO JSON file")
    export.set_defaults(func=run_export_gt)


def run_splits(args: argparse.Namespace) -> int:
    from fastsegm.data.splits import write_splits

    counts = write_splits(args.dataset, args.root, args.out, keyframes=args.keyframes,
                          val_list=args.val_split)
    print(" ".join(f"{name}={count}" for name, count in counts.items()), f"-> {args.out}")
    return 0


def run_validate(args: argparse.Namespace) -> int:
    from fastsegm.data.validate import validate_dataset
    from fastsegm.progress import wanted

    problems = validate_dataset(args.dataset, args.root, progress=wanted(args),
                                keyframes=args.keyframes)
    for problem in problems:
        print(problem)
    print(f"{args.root}: {len(problems)} problem{'s' if len(problems) != 1 else ''}")
    return 1 if problems else 0


def run_export_gt(args: argparse.Namespace) -> int:
    from fastsegm.data.coco_writers import export_gt
    from fastsegm.progress import wanted

    counts = export_gt(args.dataset, args.root, args.split, args.out, progress=wanted(args))
    print(f"{counts['images']} images, {counts['annotations']} annotations "
          f"({counts['skipped_instances']} invisible instances skipped) -> {args.out}")
    return 0
