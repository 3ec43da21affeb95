"""`fastsegm spread`: results.csv of each pre-training seed -> spread.csv and spread.md."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    spread = subparsers.add_parser(
        "spread", help="the spread of every mAP across pre-training seeds and trials -> spread.csv, spread.md",
        description="Read one results.csv per pre-training seed (`fastsegm tabulate`) and write, for every "
                    "configuration (dataset, method, head, variant, model, n_B, budget, shuffle) and mAP, the "
                    "mean over seeds of the trial means, its sample std across seeds, the mean within-seed "
                    "std across trials, the min and max trial, and the seed and trial counts (spread.csv), "
                    "plus a table per dataset (spread.md). The `spread` target of the workflow runs it "
                    "(docs/workflow.md).")
    spread.add_argument("--results", nargs="+", required=True, metavar="RESULTS_CSV",
                        help="results.csv of each pre-training seed's run, in --pretrain-seeds order")
    spread.add_argument("--pretrain-seeds", nargs="+", required=True, type=int, metavar="SEED",
                        help="the pre-training seed of each --results file")
    spread.add_argument("--out-csv", required=True, help="spread.csv to write")
    spread.add_argument("--out-md", required=True, help="spread.md to write")
    spread.add_argument("--claims", nargs="+", metavar="CLAIMS_CSV",
                        help="the report's claims.csv of each seed's run, in --pretrain-seeds order: each "
                             "claim's status per seed, and whether it is the same for all, go to "
                             "--out-claims-csv and to spread.md")
    spread.add_argument("--out-claims-csv", help="spread_claims.csv to write (with --claims)")
    spread.set_defaults(func=run_spread)


def run_spread(args: argparse.Namespace) -> int:
    from fastsegm.spread.claims import claim_spreads, write_claims_csv
    from fastsegm.spread.compute import spread_of
    from fastsegm.spread.write import write_spread

    if bool(args.claims) != bool(args.out_claims_csv):
        raise ValueError("give --claims and --out-claims-csv together")
    spreads = spread_of(args.results, args.pretrain_seeds)
    claims = claim_spreads(args.claims, args.pretrain_seeds) if args.claims else []
    write_spread(spreads, args.pretrain_seeds, args.results, args.out_csv, args.out_md, claims)
    if args.claims:
        write_claims_csv(claims, args.pretrain_seeds, args.out_claims_csv)
    print(f"wrote {args.out_csv} ({len(spreads)} rows) and {args.out_md}"
          + (f"; {args.out_claims_csv}: {sum(c.stable is False for c in claims)} of {len(claims)} claims "
             f"decided differently by the seeds, {sum(c.stable is None for c in claims)} not decided by every "
             "seed" if args.claims else ""))
    return 0
