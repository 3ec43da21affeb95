"""`fastsegm report`: tables, trade-off figures, timings, claims and report.md of a run."""

from __future__ import annotations

import argparse


def _n_B_pair(text: str) -> tuple[str, int]:
    method, sep, value = text.partition("=")
    if not sep or not method or not value.isdigit() or int(value) < 1:
        raise argparse.ArgumentTypeError(f"expected METHOD=N with N >= 1 (e.g. ours=10), got {text!r}")
    return method, int(value)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "report", help="tables, figures, timings, claims and report.md from a results folder",
        description="Read the metrics JSON, timing CSV and provenance files under --results (never models) "
                    "and write tables/, figures/, timings/, claims.csv and report.md under --out.")
    parser.add_argument("--results", required=True, help="results folder, e.g. results/tiny")
    parser.add_argument("--out", required=True, help="output folder, e.g. paper_figures/tiny")
    parser.add_argument("--run", default=None, help="use only the files whose meta.run is this")
    parser.add_argument("--trials", type=int, default=None,
                        help="trials each configuration should have (default: the config, else the most seen)")
    parser.add_argument("--n-B", dest="n_B", type=_n_B_pair, action="append", default=[], metavar="METHOD=N",
                        help="n_B of a method's benchmark row when an n_B sweep was run (repeatable)")
    parser.add_argument("--claims", default=None, help="claims file (default: the package's claims.yaml)")
    parser.add_argument("--published", default=None,
                        help="published numbers (default: the package's published.yaml)")
    parser.set_defaults(func=run_report)


def run_report(args: argparse.Namespace) -> int:
    from fastsegm.reporting.report import build_report

    report = build_report(args.results, args.out, run=args.run, trials=args.trials, n_B=dict(args.n_B),
                          claims_path=args.claims, published_path=args.published)
    counts: dict[str, int] = {}
    for claim in report.claims:
        counts[claim.status] = counts.get(claim.status, 0) + 1
    summary = ", ".join(f"{n} {status}" for status, n in sorted(counts.items()))
    print(f"wrote {report.out_dir / 'report.md'} and {len(report.files)} files; claims: {summary}")
    return 0
