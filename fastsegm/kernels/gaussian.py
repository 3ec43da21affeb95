"""The Gaussian kernel k(x, x') = exp(-||x - x'||^2 / (2 sigma^2)), one GEMM per block of rows."""

from __future__ import annotations

import math
from typing import Any

import torch


class GaussianKernel:
    """Gaussian (RBF) kernel with bandwidth `sigma` (SPEC.md s3).

    The squared distance is expanded as ||x||^2 + ||y||^2 - 2 x.y so that each block costs one
    GEMM plus three in-place element-wise passes; the exponent is clamped at 0 because rounding can
    make a tiny distance negative (k must stay <= 1).
    """

    name = "gaussian"

    def __init__(self, sigma: float) -> None:
        self.sigma = sigma

    @property
    def gamma(self) -> float:
        """1 / (2 sigma^2), after checking sigma."""
        sigma = float(self.sigma)
        if not math.isfinite(sigma) or sigma <= 0:
            raise ValueError(f"GaussianKernel: sigma must be a positive finite number, got {self.sigma!r}")
        return 1.0 / (2.0 * sigma * sigma)

    def column_bias(self, Y: torch.Tensor) -> torch.Tensor:
        """-gamma ||y||^2 per row of Y (m,): computed once per call, reused by every block."""
        return (Y * Y).sum(dim=1).mul_(-self.gamma)

    def block(self, X_block: torch.Tensor, Y: torch.Tensor, column_bias: torch.Tensor,
              out: torch.Tensor | None = None) -> torch.Tensor:
        """Kernel rows k(X_block, Y).

        Takes: X_block (b, d) and Y (m, d) of one dtype and device; `column_bias` from
        `column_bias(Y)`; an optional output buffer (b, m) to write into.
        Returns: (b, m) in X_block's dtype.
        """
        gamma = self.gamma
        if out is None:
            out = torch.empty(X_block.shape[0], Y.shape[0], dtype=X_block.dtype, device=X_block.device)
        # out = -gamma ||y||^2 + 2 gamma x.y, then - gamma ||x||^2: the exponent -gamma ||x - y||^2.
        torch.addmm(column_bias.unsqueeze(0), X_block, Y.T, beta=1.0, alpha=2.0 * gamma, out=out)
        row_bias = (X_block * X_block).sum(dim=1, keepdim=True).mul_(gamma)
        out.sub_(row_bias).clamp_(max=0.0).exp_()
        return out

    def __call__(self, X: torch.Tensor, Y: torch.Tensor, block_rows: int = 2048) -> torch.Tensor:
        """The full kernel matrix k(X, Y).

        Takes: X (n, d), Y (m, d), same dtype and device; `block_rows` rows of X per GEMM (bounds the
        temporaries to block_rows x d beyond the (n, m) result).
        Returns: (n, m) tensor. Raises ValueError for mismatched shapes, dtypes or devices.
        """
        if X.ndim != 2 or Y.ndim != 2 or X.shape[1] != Y.shape[1]:
            raise ValueError(
                f"GaussianKernel: X and Y must be (n, d) and (m, d), got {tuple(X.shape)} and {tuple(Y.shape)}")
        if X.dtype != Y.dtype or X.device != Y.device:
            raise ValueError(
                f"GaussianKernel: X and Y must share dtype and device, got {X.dtype}/{X.device} and "
                f"{Y.dtype}/{Y.device}")
        bias = self.column_bias(Y)
        out = torch.empty(X.shape[0], Y.shape[0], dtype=X.dtype, device=X.device)
        step = max(1, int(block_rows))
        for start in range(0, X.shape[0], step):
            stop = min(start + step, X.shape[0])
            self.block(X[start:stop], Y, bias, out=out[start:stop])
        return out

    def get_params(self) -> dict[str, Any]:
        """JSON-able description: {"name": "gaussian", "sigma": ...}."""
        return {"name": self.name, "sigma": float(self.sigma)}

    def __repr__(self) -> str:
        return f"GaussianKernel(sigma={self.sigma!r})"


def kernel_from_params(params: dict[str, Any] | Any) -> GaussianKernel:
    """Rebuild a kernel from `get_params()` output (a kernel object passes through).

    Raises ValueError for an unknown kernel name or a missing sigma.
    """
    if hasattr(params, "block") and hasattr(params, "get_params"):
        return params
    if not isinstance(params, dict) or params.get("name") != GaussianKernel.name:
        raise ValueError(f"unknown kernel description {params!r}; expected {{'name': 'gaussian', 'sigma': ...}}")
    if "sigma" not in params:
        raise ValueError(f"kernel description {params!r} has no 'sigma'")
    return GaussianKernel(float(params["sigma"]))
