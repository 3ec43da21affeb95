"""`fastsegm bench-kernels`: the speed benchmark of the kernel solver (see kernels/benchmark.py).

Outside the `fastsegm.kernels` package (as predict_commands.py is outside its packages): that
package imports torch on import, and `fastsegm --help` imports every command module.
"""

from __future__ import annotations

import argparse


def _int_list(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"expected positive integers, got {text!r}")
    return values


def register(subparsers) -> None:
    """Add the `bench-kernels` subcommand."""
    parser = subparsers.add_parser(
        "bench-kernels", help="time FALKON against scikit-learn Nystroem+RidgeClassifier and the GEMM floors",
        description="Fit / predict time and test accuracy of this FALKON (preconditioned CG, at most 20 "
                    "iterations, no intercept), scikit-learn's Nystroem(M) + RidgeClassifier (exact Cholesky "
                    "solve, fitted intercept) and plain-GEMM floors (K_Mn K_nM in float32 and in float64), on "
                    "the same float32 data, grid n x d x M. The CSV labels each row's solver, iterations, "
                    "intercept and dtype.")
    parser.add_argument("--out", default="results/bench/kernels.csv", help="CSV to write (default: %(default)s)")
    parser.add_argument("--quick", action="store_true", help="one small configuration, one repeat (smoke test)")
    parser.add_argument("--n", type=_int_list, help="training sizes, e.g. 2000,10000,50000 (default: the grid)")
    parser.add_argument("--d", type=_int_list, help="feature dimensions (default: 256,1024)")
    parser.add_argument("--M", type=_int_list, help="numbers of centres (default: 500,1000)")
    parser.add_argument("--n-test", type=int, default=10000, help="test points (default: %(default)s)")
    parser.add_argument("--repeats", type=int, help="timed repeats, the median is kept (default: 3; --quick: 1)")
    parser.add_argument("--threads", type=int, default=2, help="torch / BLAS threads (default: %(default)s)")
    parser.add_argument("--sigma", type=float, default=2.0, help="Gaussian kernel sigma (default: %(default)s)")
    parser.add_argument("--penalty", type=float, default=1e-6, help="lambda (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="data and centre seed (default: %(default)s)")
    parser.set_defaults(func=run_bench_kernels)


def run_bench_kernels(args: argparse.Namespace) -> int:
    """Run the grid, write the CSV atomically, print the ratio summary."""
    import csv

    from fastsegm.atomic import atomic_open
    from fastsegm.kernels.benchmark import COLUMNS, FULL_GRID, QUICK_GRID, format_rows, run_benchmark, summary_lines
    from fastsegm.progress import wanted

    base = QUICK_GRID if args.quick else FULL_GRID
    grid = {key: getattr(args, key) or base[key] for key in ("n", "d", "M")}
    repeats = args.repeats if args.repeats is not None else (1 if args.quick else 3)
    if repeats < 1 or args.threads < 1 or args.n_test < 1:
        raise ValueError("--repeats, --threads and --n-test must be >= 1")
    if max(grid["M"]) > min(grid["n"]):
        raise ValueError(f"every M ({grid['M']}) must be <= every n ({grid['n']}): scikit-learn's Nystroem needs it")
    rows = run_benchmark(grid, repeats=repeats, threads=args.threads, n_test=args.n_test, sigma=args.sigma,
                         penalty=args.penalty, seed=args.seed, progress=wanted(args))
    with atomic_open(args.out, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(format_rows(rows))
    print("\n".join(summary_lines(rows)))
    print(f"wrote {args.out}")
    return 0
