"""`fastsegm tabulate` (metrics + timings -> the tidy tables) and `fastsegm report` (tables -> report.md)."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    tabulate = subparsers.add_parser(
        "tabulate", help="metrics JSON + timing CSVs (+ speed and stream files) -> results.csv, per_class.csv, "
                         "timings.csv",
        description="Join the metrics files of a run with its timing CSVs into the tidy tables the report "
                    "reads: results.csv (one row per metrics file: meta, model, mAPs, COCO cross-check, "
                    "train time), per_class.csv (one row per metrics file and class) and timings.csv "
                    "(every timing row, checked). Every file is checked before anything is written.")
    tabulate.add_argument("--metrics", nargs="+", required=True, metavar="FILE",
                          help="metrics JSON files (written by `fastsegm evaluate`)")
    tabulate.add_argument("--timings", nargs="*", default=[], metavar="FILE",
                          help="timing CSV files (written by train / finetune)")
    tabulate.add_argument("--speeds", nargs="*", default=[], metavar="FILE",
                          help="prediction speed files (`{stem}.speed.json`, written by `fastsegm predict "
                               "--models`): each model's test images per second, results.csv's predict_fps")
    tabulate.add_argument("--streams", nargs="*", default=[], metavar="FILE",
                          help="stream files (`stream.json`, written by `fastsegm stream --method M --variant V`): "
                               "the rate, extraction FPS and time from the last frame to a ready model of "
                               "each stream-trained model, results.csv's stream columns")
    tabulate.add_argument("--results-csv", required=True, help="results.csv to write")
    tabulate.add_argument("--timings-csv", required=True, help="timings.csv to write")
    tabulate.add_argument("--per-class-csv", default=None,
                          help="per-class APs to write (default: per_class.csv beside --results-csv)")
    tabulate.set_defaults(func=run_tabulate)

    report = subparsers.add_parser(
        "report", help="tables, figures, timings, claims and report.md from the tidy tables",
        description="Read results.csv, timings.csv and per_class.csv (`fastsegm tabulate`; or, for older runs, the files "
                    "under --results) and the methods file, and write tables/, figures/, timings/, "
                    "claims.csv and report.md under --out. Labels, order, colours, the paper method each "
                    "method plays, benchmark n_B and trials come from the methods file.")
    report.add_argument("--results-csv", help="results.csv of the run")
    report.add_argument("--timings-csv", help="timings.csv of the run")
    report.add_argument("--per-class-csv", default=None,
                        help="per_class.csv of the run (`fastsegm tabulate`): its APs and precision / recall "
                             "points make the per-class and precision / recall figures (without it, none)")
    report.add_argument("--results", default=None, metavar="DIR",
                        help="instead of the two tables: find the metrics, timing and provenance files "
                             "under DIR (results written before `fastsegm tabulate` existed)")
    report.add_argument("--methods", required=True, metavar="METHODS_YAML",
                        help="the methods file: methods (name, label, color, kind, protocol/baseline, head, "
                             "benchmark_n_B), variants, trials")
    report.add_argument("--out", required=True, help="output folder, e.g. paper_figures/tiny")
    report.add_argument("--provenance", action="append", default=[], metavar="FILE",
                        help="a provenance JSON of the run (repeatable), shown in the report")
    report.add_argument("--tuning", nargs="*", default=[], metavar="TUNE_CSV",
                        help="the tune.csv files of `fastsegm tune` (one per dataset and method): their "
                             "grids and choices become the report's tuning tables")
    report.add_argument("--incremental", nargs="*", default=[], metavar="INCREMENTAL_CSV",
                        help="incremental.csv files of `fastsegm incremental` runs (the incremental curves; "
                             "docs/incremental.md)")
    report.add_argument("--false-positives", nargs="*", default=[], metavar="FALSE_POSITIVES_CSV",
                        help="false_positives.csv files of `fastsegm incremental` runs (the false-positive "
                             "tables; docs/incremental.md#false-positives)")
    report.add_argument("--depth-masks", nargs="*", default=[], metavar="DEPTH_MASKS_JSON",
                        help="depth_masks.json files of `fastsegm depth-masks` (what the depth extraction kept, "
                             "beside the depth-mask variant's table; docs/robot.md#ground-truth-from-depth)")
    report.add_argument("--contact-sheets", nargs="*", default=[], metavar="PNG",
                        help="PNGs of test predictions inside --out (`fastsegm contact-sheet`) to show")
    report.add_argument("--pretrain-curve", default=None, metavar="CURVE_CSV",
                        help="the run's pretrain_curve.csv (`fastsegm pretrain --curve-csv`): the pre-training "
                             "section and figure")
    report.add_argument("--run", default=None, help="use only the rows whose meta.run is this")
    report.add_argument("--trials", type=int, default=None,
                        help="trials each configuration should have (default: the methods file's, else the "
                             "provenance's, else the most seen)")
    report.add_argument("--claims", default=None, help="claims file (default: the package's claims.yaml)")
    report.add_argument("--published", default=None,
                        help="published numbers (default: the package's published.yaml)")
    report.set_defaults(func=run_report)


def run_tabulate(args: argparse.Namespace) -> int:
    from fastsegm.reporting.tidy import tabulate

    counts = tabulate(args.metrics, args.timings, args.results_csv, args.timings_csv, args.per_class_csv,
                      args.speeds, args.streams)
    print(f"wrote {args.results_csv} ({counts['results']} rows, per-class {counts['per_class']}) and "
          f"{args.timings_csv} ({counts['timings']} rows)")
    return 0


def run_report(args: argparse.Namespace) -> int:
    from fastsegm.reporting.methods import load_methods
    from fastsegm.reporting.report import build_report

    tables = (args.results_csv, args.timings_csv)
    if args.results is not None:
        if any(tables) or args.per_class_csv:
            raise ValueError("give --results-csv and --timings-csv (and --per-class-csv), or --results DIR, "
                             "not both")
        from fastsegm.reporting.collect import collect
        from fastsegm.reporting.tidy import read_provenance

        collected = collect(args.results, args.run)
        collected.provenance += [read_provenance(p) for p in args.provenance]
    else:
        if not all(tables):
            raise ValueError("give --results-csv and --timings-csv (written by `fastsegm tabulate`), "
                             "or --results DIR")
        from fastsegm.reporting.tidy import load_tables

        collected = load_tables(args.results_csv, args.timings_csv, args.provenance, args.run, args.per_class_csv)
    report = build_report(collected, args.out, load_methods(args.methods), run=args.run, trials=args.trials,
                          claims_path=args.claims, published_path=args.published, tuning=args.tuning,
                          incremental=args.incremental, contact_sheets=args.contact_sheets,
                          false_positives=args.false_positives, depth_masks=args.depth_masks,
                          pretrain_curve=args.pretrain_curve)
    counts: dict[str, int] = {}
    for claim in report.claims:
        counts[claim.status] = counts.get(claim.status, 0) + 1
    summary = ", ".join(f"{n} {status}" for status, n in sorted(counts.items()))
    print(f"wrote {report.out_dir / 'report.md'} and {len(report.files)} files; claims: {summary}")
    return 0
