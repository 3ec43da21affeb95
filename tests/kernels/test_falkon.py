"""FALKON against exact kernel ridge regression, precision, multi-output, memory cap, centres."""

import numpy as np
import pytest
import torch

from fastsegm.kernels import Falkon, FalkonOptions, GaussianKernel


def _exact_krr_reference(X, y, X_test, sigma, penalty, slow_kernel):
    """alpha = (K + n lambda I)^-1 y, the minimiser of (1/n)||K a - y||^2 + lambda a^T K a."""
    n = X.shape[0]
    K = slow_kernel(X, X, sigma).numpy()
    alpha = np.linalg.solve(K + n * penalty * np.eye(n), y.numpy())
    return torch.from_numpy(slow_kernel(X_test, X, sigma).numpy() @ alpha)


def _relative(a, b):
    return float(torch.linalg.norm(a - b) / torch.linalg.norm(b))


def test_m_equals_n_is_exact_krr(generator, slow_gaussian_kernel, two_moons_like):
    n, sigma, penalty = 120, 1.2, 1e-3
    X, y = two_moons_like(n, 3, generator)
    X_test, _ = two_moons_like(40, 3, generator)
    model = Falkon(GaussianKernel(sigma), penalty, M=n, maxiter=50, seed=0).fit(X, y)
    assert model.centers_.shape == (n, 3)
    reference = _exact_krr_reference(X, y, X_test, sigma, penalty, slow_gaussian_kernel)
    assert _relative(model.predict(X_test), reference) < 1e-6


def test_m_equals_n_matches_sklearn_kernel_ridge(generator, two_moons_like):
    from sklearn.kernel_ridge import KernelRidge

    n, sigma, penalty = 200, 0.8, 1e-4
    X, y = two_moons_like(n, 4, generator)
    X_test, _ = two_moons_like(50, 4, generator)
    ours = Falkon(GaussianKernel(sigma), penalty, M=n, maxiter=50, seed=1).fit(X, y).predict(X_test)
    theirs = KernelRidge(alpha=penalty * n, kernel="rbf", gamma=1 / (2 * sigma ** 2)).fit(X.numpy(), y.numpy())
    assert _relative(ours, torch.from_numpy(theirs.predict(X_test.numpy()))) < 1e-6


def test_m_larger_than_n_uses_all_points(generator, two_moons_like):
    X, y = two_moons_like(30, 2, generator)
    model = Falkon(GaussianKernel(1.0), 1e-3, M=1000, seed=0).fit(X, y)
    assert model.centers_.shape == (30, 2) and model.alpha_.shape == (30, 1)


def test_float32_agrees_with_float64_at_smallest_lambda():
    """lambda = 1e-7 (the smallest of docs/method.md#protocols) on features normalised to mean norm
    20, sigma = 10."""
    g = torch.Generator().manual_seed(5)
    n, d, m = 2000, 64, 300
    codes = torch.randn(n + 500, 8, generator=g, dtype=torch.float64)
    X = codes @ torch.randn(8, d, generator=g, dtype=torch.float64)
    X += 0.3 * torch.randn(n + 500, d, generator=g, dtype=torch.float64)
    X *= 20 / X.norm(dim=1).mean()
    y = torch.where(torch.sin(2 * codes[:, 0]) + 0.5 * codes[:, 1] ** 2 - 0.5 > 0, 1.0, -1.0)
    fit = lambda data, labels: Falkon(GaussianKernel(10.0), 1e-7, m, seed=0).fit(data, labels)
    p64 = fit(X[:n], y[:n]).predict(X[n:])
    model32 = fit(X[:n].float(), y[:n].float())
    p32 = model32.predict(X[n:].float())
    assert p32.dtype == torch.float32 and model32.alpha_.dtype == torch.float64
    assert _relative(p32.double(), p64) < 1e-3
    assert float((torch.sign(p32.double()) == torch.sign(p64)).double().mean()) > 0.999
    assert float((torch.sign(p64) == y[n:]).double().mean()) > 0.8  # the problem is learnt at all


def test_multi_output_equals_separate_fits(generator, two_moons_like):
    X, y = two_moons_like(300, 3, generator)
    Y = torch.stack([y, -y, X[:, 2]], dim=1)
    # lambda large enough for CG to converge: unconverged CG iterates amplify rounding differences.
    make = lambda: Falkon(GaussianKernel(1.0), 1e-2, M=60, seed=3)
    joint = make().fit(X, Y)
    assert joint.predict(X[:7]).shape == (7, 3)
    for column in range(3):
        alone = make().fit(X, Y[:, column])
        assert alone.predict(X[:7]).shape == (7,)
        torch.testing.assert_close(joint.predict(X)[:, column], alone.predict(X), rtol=1e-9, atol=1e-10)


def test_memory_cap_bounds_blocks_without_changing_results(generator, two_moons_like, monkeypatch):
    X, y = two_moons_like(500, 4, generator)
    free = Falkon(GaussianKernel(1.0), 1e-2, M=50, seed=0).fit(X, y)
    block_sizes = []
    original = GaussianKernel.blocks
    monkeypatch.setattr(GaussianKernel, "blocks",
                        lambda self, Y, max_rows, *args, **kwargs: block_sizes.append(max_rows) or
                        original(self, Y, max_rows, *args, **kwargs))
    cap = 200_000  # the 5 M^2 float64 matrices take 100 kB: about 110 rows of kernel blocks fit beside them
    capped = Falkon(GaussianKernel(1.0), 1e-2, M=50, seed=0, options=FalkonOptions(max_memory_bytes=cap)).fit(X, y)
    assert 50 < block_sizes[0] < 200
    torch.testing.assert_close(capped.predict(X), free.predict(X), rtol=1e-9, atol=1e-10)
    assert FalkonOptions(max_memory_bytes=1000 + 60 * 8).block_rows_for(8, 1000, 500) == 60
    with pytest.raises(ValueError, match="max_memory_bytes=1000 is too small"):
        Falkon(GaussianKernel(1.0), 1e-4, M=50, options=FalkonOptions(max_memory_bytes=1000)).fit(X, y)


def test_balanced_centres_and_fitted_attributes(generator, two_moons_like):
    X, y = two_moons_like(400, 3, generator)
    y[:360] = -1.0  # 40 positives or fewer
    model = Falkon(GaussianKernel(1.0), 1e-4, M=100, center_selection="balanced", seed=0).fit(X, y)
    chosen = y[model.center_indices_]
    assert int((chosen > 0).sum()) == min(50, int((y > 0).sum()))
    assert model.n_features_in_ == 3
    assert set(model.fit_times_) == {"centers", "kernel_products", "preconditioner", "conjugate_gradient", "total"}
    assert model.cg_residuals_.shape[0] <= 21


def test_seed_makes_fits_reproducible(generator, two_moons_like):
    X, y = two_moons_like(200, 3, generator)
    a = Falkon(GaussianKernel(1.0), 1e-4, M=40, seed=9).fit(X, y)
    b = Falkon(GaussianKernel(1.0), 1e-4, M=40, seed=9).fit(X, y)
    assert torch.equal(a.centers_, b.centers_) and torch.equal(a.alpha_, b.alpha_)


def test_options_dtype_and_empty_predict(generator, two_moons_like):
    X, y = two_moons_like(100, 3, generator)
    model = Falkon(GaussianKernel(1.0), 1e-3, M=20, seed=0, options={"dtype": "float32"}).fit(X, y)
    assert model.centers_.dtype == torch.float32
    assert model.predict(X[:0]).shape == (0,)


def test_float64_gram_keeps_cg_convergent():
    """float32 data, lambda = 1e-5: a float32 K_Mn K_nM makes H indefinite and CG diverge; ours converges."""
    from fastsegm.kernels.benchmark import tanh_teacher_problem
    from fastsegm.kernels.conjugate_gradient import conjugate_gradient
    from fastsegm.kernels.preconditioner import FalkonPreconditioner

    problem = tanh_teacher_problem(3000, 10, 32, seed=0)
    X, y = problem.X_train, problem.y_train
    n, sigma, penalty = X.shape[0], 4.0, 1e-5
    model = Falkon(GaussianKernel(sigma), penalty, M=300, seed=0).fit(X, y)
    assert float(model.cg_residuals_[-1, 0]) < 0.01 * float(model.cg_residuals_[0, 0])
    # The float32 product the fit avoids, on the same centres:
    knm = GaussianKernel(sigma)(X, model.centers_)
    kmm = GaussianKernel(sigma)(model.centers_.double(), model.centers_.double())
    hessian32 = (knm.T @ knm).double() / n + penalty * kmm
    assert float(torch.linalg.eigvalsh(hessian32)[0]) < 0
    precond = FalkonPreconditioner(kmm, penalty, 1e-5)
    rhs = precond.apply_t(knm.T.double() @ y.double().unsqueeze(1) / n)
    _, residuals = conjugate_gradient(lambda v: precond.apply_t(hessian32 @ precond.apply(v)), rhs, 20, 1e-7)
    assert float(residuals[-1, 0]) > float(residuals[0, 0])


def test_gram_accumulator_paths_agree(generator):
    from fastsegm.kernels.nystrom import GramAccumulator

    blocks = [torch.rand(n, 70, generator=generator, dtype=torch.float64) for n in (5, 33, 64)]
    exact = sum(b.T @ b for b in blocks)
    for use_blas, width in ((None, 500), (False, 500), (False, 20)):  # BLAS dsyrk, torch 1 and 4 groups
        accumulator = GramAccumulator(70, torch.device("cpu"), use_blas=use_blas, group_width=width)
        for block in blocks:
            accumulator.add(block)
        torch.testing.assert_close(accumulator.result(), exact, rtol=1e-13, atol=1e-12)


def test_threads_option_is_applied_and_restored(generator, two_moons_like, monkeypatch):
    X, y = two_moons_like(200, 3, generator)
    before = torch.get_num_threads()
    seen = []
    original = Falkon._solve
    monkeypatch.setattr(Falkon, "_solve", lambda self, *args: seen.append(torch.get_num_threads()) or
                        original(self, *args))
    model = Falkon(GaussianKernel(1.0), 1e-3, M=20, seed=0, options=FalkonOptions(threads=1)).fit(X, y)
    assert seen == [1] and torch.get_num_threads() == before
    model.predict(X)
    assert torch.get_num_threads() == before
    with pytest.raises(ValueError, match="threads must be >= 1"):
        Falkon(GaussianKernel(1.0), 1e-3, M=20, options=FalkonOptions(threads=0)).fit(X, y)


def test_inputs_that_require_grad(generator, two_moons_like):
    X, y = two_moons_like(100, 3, generator)
    model = Falkon(GaussianKernel(1.0), 1e-3, M=20, seed=0).fit(X.clone().requires_grad_(), y)
    scores = model.predict(X.clone().requires_grad_())
    assert not scores.requires_grad and not model.centers_.requires_grad
