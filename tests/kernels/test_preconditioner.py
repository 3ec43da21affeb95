"""The preconditioner works (docs/method.md#falkon), and this test would catch a lower-triangular factor."""

import pytest
import torch

from fastsegm.kernels import GaussianKernel
from fastsegm.kernels.conjugate_gradient import conjugate_gradient
from fastsegm.kernels.options import preconditioner_epsilon
from fastsegm.kernels.preconditioner import FalkonPreconditioner

ITERATIONS = 10


class LowerFactorPreconditioner:
    """The deliberately wrong variant: lower Cholesky factors L (K = L L^T) in the roles of T and A."""

    def __init__(self, kmm, penalty, epsilon):
        m = kmm.shape[0]
        eye = torch.eye(m, dtype=torch.float64)
        self.T = torch.linalg.cholesky(kmm + epsilon * m * eye)
        self.A = torch.linalg.cholesky(self.T @ self.T.T / m + penalty * eye)

    def apply(self, v):
        return torch.linalg.solve_triangular(self.T, torch.linalg.solve_triangular(self.A, v, upper=False), upper=False)

    def apply_t(self, v):
        w = torch.linalg.solve_triangular(self.T.mT, v, upper=True)
        return torch.linalg.solve_triangular(self.A.mT, w, upper=True)


@pytest.fixture(scope="module")
def problem():
    """n >> M with uniform centres: n = 5000, M = 200, d = 5, sigma = 1.5, lambda = 1e-2."""
    g = torch.Generator().manual_seed(0)
    n, d, m, penalty = 5000, 5, 200, 1e-2
    X = torch.randn(n, d, generator=g, dtype=torch.float64)
    y = torch.sign(torch.sin(2 * X[:, :1]))
    kernel = GaussianKernel(1.5)
    centers = X[torch.randperm(n, generator=g)[:m]]
    knm, kmm = kernel(X, centers), kernel(centers, centers)
    hessian = knm.T @ knm / n + penalty * kmm
    rhs = knm.T @ y / n
    return {"H": hessian, "b": rhs, "kmm": kmm, "penalty": penalty}


def energy_error(H, alpha, exact):
    error = alpha - exact
    return float(torch.sqrt((error * (H @ error)).sum() / (exact * (H @ exact)).sum()))


def assert_preconditioner_works(precond, H, b):
    """cond(B^T H B) ~ 1 << cond(H), and preconditioned CG beats plain CG at equal iterations.

    Both CG runs minimise the same H-norm error over their Krylov spaces, so the comparison is fair.
    """
    m = H.shape[0]
    W = precond.apply_t(H @ precond.apply(torch.eye(m, dtype=torch.float64)))
    cond_w, cond_h = float(torch.linalg.cond(W)), float(torch.linalg.cond(H))
    assert cond_w < 10, f"cond(B^T H B) = {cond_w:.3g} is not close to 1"
    assert cond_w < 1e-4 * cond_h, f"cond(B^T H B) = {cond_w:.3g} not far below cond(H) = {cond_h:.3g}"
    exact = torch.linalg.solve(H, b)
    beta, _ = conjugate_gradient(lambda v: precond.apply_t(H @ precond.apply(v)), precond.apply_t(b), ITERATIONS, 0.0)
    plain, _ = conjugate_gradient(lambda v: H @ v, b, ITERATIONS, 0.0)
    preconditioned_error = energy_error(H, precond.apply(beta), exact)
    plain_error = energy_error(H, plain, exact)
    assert preconditioned_error < 1e-4, f"preconditioned CG error {preconditioned_error:.3g} after {ITERATIONS} its"
    assert plain_error > 1e-2, f"plain CG unexpectedly good ({plain_error:.3g}): the problem is too easy"


def test_upper_factor_preconditioner_works(problem):
    precond = FalkonPreconditioner(problem["kmm"], problem["penalty"], preconditioner_epsilon(torch.float64))
    assert_preconditioner_works(precond, problem["H"], problem["b"])
    assert torch.equal(precond.T, precond.T.triu()) and torch.equal(precond.A, precond.A.triu())


def test_lower_factor_is_caught(problem):
    wrong = LowerFactorPreconditioner(problem["kmm"], problem["penalty"], preconditioner_epsilon(torch.float64))
    with pytest.raises(AssertionError, match="not close to 1"):
        assert_preconditioner_works(wrong, problem["H"], problem["b"])


def test_conjugate_gradient_solves_spd_system():
    g = torch.Generator().manual_seed(2)
    Q = torch.randn(30, 30, generator=g, dtype=torch.float64)
    A = Q @ Q.T + 30 * torch.eye(30, dtype=torch.float64)
    b = torch.randn(30, 3, generator=g, dtype=torch.float64)
    x, residuals = conjugate_gradient(lambda v: A @ v, b, 100, 1e-10)
    torch.testing.assert_close(x, torch.linalg.solve(A, b), rtol=1e-8, atol=1e-9)
    assert residuals.shape[1] == 3 and float(residuals[-1].max()) < 1e-10
    assert residuals.shape[0] < 101  # stopped early on the residual rule


def test_conjugate_gradient_from_zero_stops_at_maxiter():
    A = torch.diag(torch.arange(1.0, 51.0, dtype=torch.float64))
    b = torch.ones(50, 1, dtype=torch.float64)
    x, residuals = conjugate_gradient(lambda v: A @ v, b, 3, 1e-7)
    assert residuals.shape[0] == 4 and float(residuals[0, 0]) == pytest.approx(50 ** 0.5)
    zero, history = conjugate_gradient(lambda v: A @ v, torch.zeros(50, 1, dtype=torch.float64), 20, 1e-7)
    assert history.shape[0] == 1 and float(zero.abs().max()) == 0.0
