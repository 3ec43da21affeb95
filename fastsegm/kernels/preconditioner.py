"""FALKON's Cholesky preconditioner, with the upper-triangular conventions of
docs/method.md#falkon.

With K_MM + eps M I = T^T T (T upper) and T T^T / M + lambda I = A^T A (A upper), B = T^-1 A^-1
satisfies B B^T ~ H^-1 for H = K_Mn K_nM / n + lambda K_MM and uniform centres: K_Mn K_nM / n is
close to K_MM^2 / M, and T^-T (K_MM^2 / M + lambda K_MM) T^-1 = T T^T / M + lambda I = A^T A, so
B^T H B ~ I. (A lower factor L in the role of T breaks the middle identity: L^-T K_MM L^-1 is not
L L^T; the tests check that.) Everything here is float64.
"""

from __future__ import annotations

import torch


def upper_cholesky(matrix: torch.Tensor, what: str) -> torch.Tensor:
    """Upper factor U with matrix = U^T U. Raises ValueError when `matrix` is not positive definite."""
    factor, info = torch.linalg.cholesky_ex(matrix, upper=True)
    if int(info) != 0:
        raise ValueError(
            f"Cholesky factorisation of {what} failed (not positive definite at order {int(info)}): "
            "check the inputs for NaN / inf values, the penalty (> 0) and the kernel bandwidth")
    return factor


class FalkonPreconditioner:
    """B = T^-1 A^-1 as two triangular factors, applied by triangular solves (never inverted).

    Takes: K_MM (M, M) float64, the penalty lambda > 0, eps (1e-5 for float32 data, 1e-13 for
    float64). Raises ValueError when a factorisation fails.
    """

    def __init__(self, kmm: torch.Tensor, penalty: float, epsilon: float) -> None:
        m = kmm.shape[0]
        eye = torch.eye(m, dtype=torch.float64, device=kmm.device)
        self.T = upper_cholesky(kmm.to(torch.float64) + (epsilon * m) * eye, "K_MM + eps M I")
        inner = self.T @ self.T.T
        inner.div_(m).add_(eye, alpha=float(penalty))
        self.A = upper_cholesky(inner, "T T^T / M + lambda I")

    def apply(self, v: torch.Tensor) -> torch.Tensor:
        """B v = T^-1 (A^-1 v) for v (M, k)."""
        w = torch.linalg.solve_triangular(self.A, v, upper=True)
        return torch.linalg.solve_triangular(self.T, w, upper=True)

    def apply_t(self, v: torch.Tensor) -> torch.Tensor:
        """B^T v = A^-T (T^-T v) for v (M, k)."""
        w = torch.linalg.solve_triangular(self.T.mT, v, upper=False)
        return torch.linalg.solve_triangular(self.A.mT, w, upper=False)
