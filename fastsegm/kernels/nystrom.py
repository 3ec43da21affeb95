"""The data pass of FALKON: G = K_Mn K_nM and R = K_Mn Y, accumulated block by block in float64.

Why G is formed once instead of running CG over K_nM (the `falkon` library's way): each CG
iteration needs K_Mn (K_nM v), two passes over the n x M kernel matrix. Recomputing K_nM costs
2 n M d flops per iteration; storing it costs n M words and makes the 2 x maxiter passes
memory-bound (8 n M bytes per iteration in float32, 160 n M for maxiter = 20). Forming G costs
n M^2 flops once with a symmetric product (2 n M^2 as a plain GEMM); the 20 CG iterations then
live in M x M (about 6 M^2 flops each, negligible).
  * against recomputation, G wins whenever M < 2 x maxiter x d (always, for these features);
  * against a stored float32 K_nM, G (float64 at rate R64) wins when M / R64 < 160 / B, i.e.
    M < 160 R64 / B: about 960 on a 2-core AVX-512 CPU (R64 ~ 90 Gflop/s, B ~ 15 GB/s), a tie at
    M = 1000, and about 2400 on an H100 (R64 ~ 67 Tflop/s, B ~ 3 TB/s; 1.5 n M^2 flops with the
    2-group product used there), a clear win.
Precision decides it: the M x M products must be float64 (docs/method.md#falkon). A float32 GEMM
rounds K_Mn K_nM by about 1e-7 x ||G|| and breaks its positive semi-definiteness at that level,
which is above lambda K_MM for lambda <= 1e-5: CG on the preconditioned system then diverges
(seen at n = 10k, M = 1000). The float32 kernel rows are therefore converted to float64 per block
and G is a float64 GEMM: it is the exact Gram matrix of the rounded K_nM, so H stays positive
definite. G also needs no n x M storage, so the memory cap only bounds the block size.

The symmetric product. G is symmetric, so half its flops are redundant; torch exposes no SYRK.
On the CPU the float64 blocks go to BLAS dsyrk through scipy (n M^2 flops, about 1.3-2x faster
than torch's full float64 GEMM measured on a 2-core AVX-512 machine); elsewhere (CUDA, or without
scipy) the M columns are split into groups of about `GROUP_WIDTH` and only the group blocks on and
above the diagonal are multiplied, (s + 1) / (2 s) of the flops for s groups (narrower groups save
flops but run the GEMM less efficiently: 2 groups at M = 1000 measured best).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from fastsegm.progress import tqdm

from fastsegm.kernels.options import FalkonOptions

#: Column-group width of the torch symmetric product (s = M / width groups; M = 1000 -> 2 groups).
GROUP_WIDTH = 500


def column_groups(m: int, width: int = GROUP_WIDTH) -> list[slice]:
    """Split range(m) into about m / width contiguous, nearly equal slices."""
    count = max(1, round(m / width))
    edges = [round(i * m / count) for i in range(count + 1)]
    return [slice(edges[i], edges[i + 1]) for i in range(count) if edges[i + 1] > edges[i]]


def add_symmetric_product(gram: torch.Tensor, block: torch.Tensor, groups: list[slice]) -> None:
    """gram[upper blocks] += block^T block, upper triangle of groups only (mirror with `symmetrize`).

    Takes: gram (M, M) and block (b, M), both float64 (see the module docstring for why).
    """
    for i, rows in enumerate(groups):
        left = block[:, rows].T
        for cols in groups[i:]:
            gram[rows, cols].addmm_(left, block[:, cols])


def symmetrize(gram: torch.Tensor, groups: list[slice]) -> torch.Tensor:
    """Copy the upper group blocks into the lower ones (in place); returns gram."""
    for i, rows in enumerate(groups):
        for cols in groups[i + 1:]:
            gram[cols, rows] = gram[rows, cols].T
    return gram


def _blas_dsyrk():
    """scipy's BLAS dsyrk, or None without scipy."""
    try:
        from scipy.linalg.blas import dsyrk
    except ImportError:
        return None
    return dsyrk


class GramAccumulator:
    """G += B^T B over float64 blocks B (b, M), with a symmetric product (see the module docstring).

    `use_blas` None: BLAS dsyrk on the CPU when scipy is importable, the torch group blocks otherwise.
    """

    def __init__(self, m: int, device: torch.device, use_blas: bool | None = None,
                 group_width: int = GROUP_WIDTH) -> None:
        self.gram = torch.zeros(m, m, dtype=torch.float64, device=device)
        self.dsyrk = _blas_dsyrk() if device.type == "cpu" and use_blas is not False else None
        self.groups = column_groups(m, group_width)

    def add(self, block: torch.Tensor) -> None:
        """Accumulate block^T block; block (b, M) float64, C-contiguous, on the gram's device."""
        if self.dsyrk is None:
            add_symmetric_product(self.gram, block, self.groups)
            return
        # Row-major (b, M) is column-major (M, b): dsyrk(a = that) adds a a^T = B^T B. The column-major
        # view of the row-major gram swaps the triangles: BLAS "upper" is our lower triangle.
        target = self.gram.numpy().T
        result = self.dsyrk(1.0, block.numpy().T, trans=0, beta=1.0, c=target, overwrite_c=1, lower=0)
        if not np.shares_memory(result, target):
            target[...] = result

    def result(self) -> torch.Tensor:
        """The full symmetric G (M, M)."""
        if self.dsyrk is None:
            return symmetrize(self.gram, self.groups)
        lower = torch.tril(self.gram)
        return lower + torch.tril(self.gram, -1).T


def nystrom_products(kernel, X: torch.Tensor, centers: torch.Tensor, Y: torch.Tensor,
                     options: FalkonOptions, dtype: torch.dtype) -> tuple[torch.Tensor, torch.Tensor]:
    """G = K_Mn K_nM and R = K_Mn Y without ever holding K_nM.

    Takes: the kernel; X (n, d) on any device (blocks are moved to the centres' device and `dtype`);
    centers (M, d) in `dtype` on the compute device; Y (n, k) targets; the options (memory cap).
    Returns: G (M, M) and R (M, k), float64, on the compute device.
    Raises ValueError when the memory cap cannot hold the M x M matrices and one row.
    """
    device = centers.device
    n, d = X.shape
    m, k = centers.shape[0], Y.shape[1]
    itemsize = torch.empty((), dtype=dtype).element_size()
    # Held for the whole fit: G, K_MM, H, T, A (float64), the centres and R.
    fixed = 5 * m * m * 8 + m * (d + 2) * itemsize + m * k * 8
    # Per block row: the augmented copy of x, the exponent, the float64 kernel row, the targets.
    row_bytes = (d + 2 + m) * itemsize + (m + k) * 8
    rows = options.block_rows_for(row_bytes, fixed, n)
    gram = GramAccumulator(m, device)
    cross = torch.zeros(m, k, dtype=torch.float64, device=device)
    kernel_rows = kernel.blocks(centers, rows, out_dtype=torch.float64, check_finite=options.check_finite,
                                where="Falkon.fit")
    for start in tqdm(range(0, n, rows), total=math.ceil(n / rows), desc="kernel blocks", leave=False,
                      disable=not options.progress):
        stop = min(start + rows, n)
        block = kernel_rows(X[start:stop])  # (b, M) float64
        gram.add(block)
        cross.addmm_(block.T, Y[start:stop].to(device=device, dtype=torch.float64, non_blocking=True))
    return gram.result(), cross
