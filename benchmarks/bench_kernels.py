"""Speed benchmark of fastsegm's FALKON (issue 3): the same as `fastsegm bench-kernels`.

Usage:
    python benchmarks/bench_kernels.py                       # full grid -> results/bench/kernels.csv
    python benchmarks/bench_kernels.py --quick --out /tmp/kernels.csv

The CSV compares, on the same data and in the same run, fit time, predict time (10k points) and test
accuracy of this FALKON (preconditioned CG, at most 20 iterations, no intercept), scikit-learn
Nystroem(M) + RidgeClassifier (exact Cholesky solve, fitted intercept) and plain-GEMM floors (K_nM and
K_Mn K_nM, the latter in float32 and in float64), over n in {2k, 10k, 50k}, d in {256, 1024}, M in {500, 1000}, 2 threads, float32, median
of 3 repeats, with the ratios on the `falkon` rows. See fastsegm/kernels/benchmark.py.
"""

import sys

from fastsegm.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench-kernels", *sys.argv[1:]]))
