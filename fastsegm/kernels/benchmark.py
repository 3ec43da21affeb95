"""`fastsegm bench-kernels`: FALKON against scikit-learn's Nystroem + RidgeClassifier and the GEMM floors.

Same run, same data, per (n, d, M): fit time, predict time on 10k points and test accuracy of
  * falkon: this package's solver (float32 data and kernel rows, the M x M products in float64,
    uniform centres): an *iterative* solver, preconditioned CG for at most maxiter = 20 iterations
    (fewer when the residual falls below 1e-7; the `iterations` column says how many ran), and
    *no intercept* (raw scores);
  * sklearn: make_pipeline(Nystroem(M), RidgeClassifier(alpha = lambda n, solver = "cholesky")),
    the same model (Nystrom kernel ridge regression with M centres) as a user would assemble it,
    but solved *exactly* (a Cholesky factorisation, what its "auto" solver picks on dense data) and
    *with a fitted intercept*, in float32 (scikit-learn keeps the input's dtype);
  * floor: what the hardware needs at least, a plain float32 GEMM for K_nM = X C^T and one for
    K_Mn K_nM (no kernel, no solve); its predict time is the GEMM X_test C^T;
  * floor_float64: the same with K_Mn K_nM in float64, the precision FALKON forms it in
    (fastsegm/kernels/nystrom.py): the floor of FALKON's own arithmetic, beside the float32 one.
The `solver`, `iterations`, `intercept` and `dtype` columns label each row, so a ratio is never
read as one between identical computations. Timings are the median of `repeats` runs;
evaluation is outside the timers. The problem is not linearly separable: labels are the sign of a
random tanh network of a 10-d latent code, its linear part removed, seen through a random
isometric embedding in R^d plus a little noise (so a Gaussian kernel can learn it while a linear
classifier scores ~50 %).
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass
from typing import Iterable

import torch

from fastsegm.kernels.falkon import Falkon
from fastsegm.kernels.gaussian import GaussianKernel

COLUMNS = ["n", "d", "M", "method", "solver", "iterations", "intercept", "dtype",
           "fit_s", "predict_s", "accuracy", "fit_s_runs", "predict_s_runs",
           "repeats", "threads", "sigma", "penalty", "n_test",
           "fit_speedup_vs_sklearn", "predict_speedup_vs_sklearn", "fit_over_floor", "fit_over_floor_float64",
           "accuracy_gap_points"]
#: CG iterations at most (FALKON's default, the paper's setting).
FALKON_MAXITER = 20
#: What each method computes: solver, intercept, dtype (the CSV's labelling columns).
METHOD_LABELS = {
    "falkon": {"solver": f"preconditioned CG (iterative, at most {FALKON_MAXITER} iterations)",
               "intercept": "none", "dtype": "float32 kernel, float64 M x M"},
    "sklearn": {"solver": "exact (Cholesky)", "intercept": "fitted", "dtype": "float32"},
    "floor": {"solver": "none (2 GEMMs)", "intercept": "none", "dtype": "float32"},
    "floor_float64": {"solver": "none (2 GEMMs)", "intercept": "none", "dtype": "float32 K_nM, float64 K_Mn K_nM"},
}

FULL_GRID = {"n": (2000, 10000, 50000), "d": (256, 1024), "M": (500, 1000)}
QUICK_GRID = {"n": (2000,), "d": (256,), "M": (500,)}


@dataclass
class Problem:
    """Train / test split of the tanh-teacher task (float32 features, labels in {-1, +1})."""

    X_train: torch.Tensor
    y_train: torch.Tensor
    X_test: torch.Tensor
    y_test: torch.Tensor


def tanh_teacher_problem(n_train: int, n_test: int, d: int, seed: int, latent: int = 10,
                         hidden: int = 32, noise: float = 0.05) -> Problem:
    """The benchmark task (see the module docstring); deterministic in `seed`."""
    g = torch.Generator().manual_seed(seed)
    n, latent = n_train + n_test, min(latent, d)
    f64 = torch.float64
    codes = torch.randn(n, latent, generator=g, dtype=f64)
    embedding = torch.linalg.qr(torch.randn(d, latent, generator=g, dtype=f64))[0].T  # orthonormal rows
    X = codes @ embedding + noise * torch.randn(n, d, generator=g, dtype=f64)
    weights = torch.randn(latent, hidden, generator=g, dtype=f64) * (2.0 / math.sqrt(latent))
    offsets = torch.randn(hidden, generator=g, dtype=f64)
    readout = torch.randn(hidden, generator=g, dtype=f64)
    teacher = torch.tanh(codes @ weights + offsets) @ readout
    design = torch.cat([X, torch.ones(n, 1, dtype=f64)], dim=1)
    linear = design @ torch.linalg.lstsq(design, teacher.unsqueeze(1)).solution
    y = torch.where(teacher - linear.squeeze(1) >= 0, 1.0, -1.0)
    X, y = X.float(), y.float()
    return Problem(X[:n_train].contiguous(), y[:n_train].contiguous(), X[n_train:].contiguous(),
                   y[n_train:].contiguous())


def _accuracy(scores, labels: torch.Tensor) -> float:
    scores = torch.as_tensor(scores).reshape(-1)
    predicted = torch.where(scores >= 0, 1.0, -1.0)
    return float((predicted == labels).float().mean())


def bench_config(problem: Problem, M: int, sigma: float, penalty: float, repeats: int, seed: int) -> list[dict]:
    """Rows (falkon, sklearn, floor, floor_float64) for one (n, d, M) on `problem`.

    The methods alternate within each repeat, so that load from other processes hits them alike.
    Each row carries METHOD_LABELS' solver, intercept and dtype; falkon's also the CG iterations
    its last fit ran.
    """
    from sklearn.kernel_approximation import Nystroem
    from sklearn.linear_model import RidgeClassifier
    from sklearn.pipeline import make_pipeline

    X, y, X_test, y_test = problem.X_train, problem.y_train, problem.X_test, problem.y_test
    X_np, y_np, X_test_np = X.numpy(), y.numpy(), X_test.numpy()
    n = X.shape[0]
    centers = X[torch.randperm(n, generator=torch.Generator().manual_seed(seed))[:M]].contiguous()

    def falkon_fit():
        return Falkon(GaussianKernel(sigma), penalty, M, maxiter=FALKON_MAXITER, seed=seed).fit(X, y)

    def sklearn_fit():
        pipeline = make_pipeline(Nystroem(kernel="rbf", gamma=1.0 / (2 * sigma * sigma), n_components=M,
                                          random_state=seed), RidgeClassifier(alpha=penalty * n, solver="cholesky"))
        return pipeline.fit(X_np, y_np)

    def floor_fit():
        knm = X @ centers.T
        return knm.T @ knm

    def floor_float64_fit():
        knm = (X @ centers.T).double()
        return knm.T @ knm

    methods = {
        "falkon": (falkon_fit, lambda model: model.predict(X_test)),
        "sklearn": (sklearn_fit, lambda model: model.decision_function(X_test_np)),
        "floor": (floor_fit, lambda model: X_test @ centers.T),
        "floor_float64": (floor_float64_fit, lambda model: X_test @ centers.T),
    }
    fit_runs = {name: [] for name in methods}
    predict_runs = {name: [] for name in methods}
    scores, iterations = {}, None
    for _ in range(repeats):
        for name, (fit, predict) in methods.items():
            tic = time.perf_counter()
            model = fit()
            fit_runs[name].append(time.perf_counter() - tic)
            tic = time.perf_counter()
            scores[name] = predict(model)
            predict_runs[name].append(time.perf_counter() - tic)
            if name == "falkon":
                iterations = int(model.cg_residuals_.shape[0]) - 1
            del model
    rows = []
    for name in methods:
        accuracy = float("nan") if name.startswith("floor") else _accuracy(scores[name], y_test)
        rows.append({"method": name, **METHOD_LABELS[name], "iterations": iterations if name == "falkon" else "",
                     "fit_s": statistics.median(fit_runs[name]),
                     "predict_s": statistics.median(predict_runs[name]), "accuracy": accuracy,
                     "fit_s_runs": fit_runs[name], "predict_s_runs": predict_runs[name]})
    ours, theirs, floor, floor64 = rows
    ours["fit_speedup_vs_sklearn"] = theirs["fit_s"] / ours["fit_s"]
    ours["predict_speedup_vs_sklearn"] = theirs["predict_s"] / ours["predict_s"]
    ours["fit_over_floor"] = ours["fit_s"] / floor["fit_s"]
    ours["fit_over_floor_float64"] = ours["fit_s"] / floor64["fit_s"]
    ours["accuracy_gap_points"] = 100.0 * (theirs["accuracy"] - ours["accuracy"])
    return rows


def run_benchmark(grid: dict[str, Iterable[int]], repeats: int = 3, threads: int = 2, n_test: int = 10000,
                  sigma: float = 2.0, penalty: float = 1e-6, seed: int = 0, progress: bool = True) -> list[dict]:
    """All rows of the grid (n x d x M), one problem per (n, d) shared by its M values and methods."""
    from threadpoolctl import threadpool_limits
    from fastsegm.progress import tqdm

    torch.set_num_threads(int(threads))
    configs = [(n, d, M) for n in grid["n"] for d in grid["d"] for M in grid["M"]]
    out: list[dict] = []
    problems: dict[tuple[int, int], Problem] = {}
    with threadpool_limits(limits=int(threads)):
        for n, d, M in tqdm(configs, desc="bench-kernels", unit="config", disable=not progress):
            if (n, d) not in problems:
                problems.clear()
                problems[(n, d)] = tanh_teacher_problem(n, n_test, d, seed)
            for row in bench_config(problems[(n, d)], M, sigma, penalty, repeats, seed):
                row.update({"n": n, "d": d, "M": M, "repeats": repeats, "threads": threads, "sigma": sigma, "penalty": penalty, "n_test": n_test})
                out.append(row)
    return out


def format_rows(rows: list[dict]) -> list[dict]:
    """Rows with every COLUMNS key, floats rounded for the CSV, run lists joined by ';'."""
    formatted = []
    for row in rows:
        line = {}
        for column in COLUMNS:
            value = row.get(column, "")
            if isinstance(value, list):
                value = ";".join(f"{v:.4f}" for v in value)
            elif isinstance(value, float):
                value = "" if math.isnan(value) else f"{value:.5g}"
            line[column] = value
        formatted.append(line)
    return formatted


def summary_lines(rows: list[dict]) -> list[str]:
    """Human-readable ratios of the falkon rows (the targets are for n = 50k), under a legend of
    what is compared (FALKON: CG iterations, no intercept; scikit-learn: exact, intercept)."""
    lines = [f"falkon: {METHOD_LABELS['falkon']['solver']}, no intercept; sklearn: exact Cholesky ridge with an "
             "intercept; floor / floor64: the GEMMs alone, K_Mn K_nM in float32 / float64",
             "n      d     M     iters  fit_s   sk_fit_s  floor_s  floor64_s  fit_x_sk  pred_x_sk  fit/floor  "
             "fit/floor64  acc_gap_pts"]
    by_key = {(r["n"], r["d"], r["M"], r["method"]): r for r in rows}
    for r in rows:
        if r["method"] != "falkon":
            continue
        sk, fl = by_key[(r["n"], r["d"], r["M"], "sklearn")], by_key[(r["n"], r["d"], r["M"], "floor")]
        fl64 = by_key[(r["n"], r["d"], r["M"], "floor_float64")]
        lines.append(f"{r['n']:<6} {r['d']:<5} {r['M']:<5} {r['iterations']:<6} {r['fit_s']:<7.3f} {sk['fit_s']:<9.3f} "
                     f"{fl['fit_s']:<8.3f} {fl64['fit_s']:<10.3f} "
                     f"{r['fit_speedup_vs_sklearn']:<9.2f} {r['predict_speedup_vs_sklearn']:<10.2f} "
                     f"{r['fit_over_floor']:<10.2f} {r['fit_over_floor_float64']:<12.2f} {r['accuracy_gap_points']:+.2f}")
    return lines
