import pytest
import torch

from fastsegm.kernels import NotFittedError, RLSRefiner


@pytest.fixture
def linear_problem():
    g = torch.Generator().manual_seed(4)
    X = torch.randn(400, 6, generator=g, dtype=torch.float64)
    W = torch.randn(6, 4, generator=g, dtype=torch.float64)
    b = torch.tensor([0.1, -0.2, 0.3, 0.05], dtype=torch.float64)
    return X, X @ W + b, W, b


def test_recovers_known_linear_deltas(linear_problem):
    X, T, W, b = linear_problem
    model = RLSRefiner(penalty=1e-8).fit(X.float(), T.float())
    torch.testing.assert_close(model.weight_[:-1], W, rtol=0, atol=1e-5)
    torch.testing.assert_close(model.weight_[-1] + model.mean_, b, rtol=0, atol=1e-5)
    prediction = model.predict(X[:10].float())
    assert prediction.dtype == torch.float32 and prediction.shape == (10, 4)
    torch.testing.assert_close(prediction.double(), T[:10], rtol=0, atol=1e-5)


def test_targets_are_centred(linear_problem):
    """A huge penalty shrinks W (bias included) to 0: predictions fall back to the target mean."""
    X, T, _, _ = linear_problem
    model = RLSRefiner(penalty=1e12).fit(X, T)
    torch.testing.assert_close(model.predict(X[:5]), T.mean(0).expand(5, 4), rtol=0, atol=1e-6)


def test_equals_zca_whitened_solve(linear_problem):
    """The authors' solve: whiten the centred targets, ridge, un-whiten (docs/method.md#box-refinement)."""
    X, T, _, _ = linear_problem
    g = torch.Generator().manual_seed(5)
    T = T + 0.5 * torch.randn(T.shape, generator=g, dtype=torch.float64) @ torch.randn(4, 4, generator=g, dtype=torch.float64)
    penalty = 50.0
    mean = T.mean(0)
    centred = T - mean
    covariance = centred.T @ centred / T.shape[0]
    values, vectors = torch.linalg.eigh(covariance)
    whiten = vectors @ torch.diag(values.rsqrt()) @ vectors.T
    unwhiten = vectors @ torch.diag(values.sqrt()) @ vectors.T
    design = torch.cat([X, torch.ones(X.shape[0], 1, dtype=torch.float64)], 1)
    weights = torch.linalg.solve(design.T @ design + penalty * torch.eye(7, dtype=torch.float64),
                                 design.T @ (centred @ whiten))
    authors = design @ weights @ unwhiten + mean
    torch.testing.assert_close(RLSRefiner(penalty).fit(X, T).predict(X), authors, rtol=1e-10, atol=1e-10)


def test_no_samples_predicts_zero_deltas():
    model = RLSRefiner(0.01).fit(torch.zeros(0, 5), torch.zeros(0, 4))
    assert torch.equal(model.predict(torch.randn(3, 5)), torch.zeros(3, 4))


def test_bad_inputs(linear_problem):
    X, T, _, _ = linear_problem
    with pytest.raises(ValueError, match="X has 400 samples but Y has 399 rows"):
        RLSRefiner(1.0).fit(X, T[:399])
    with pytest.raises(ValueError, match="penalty must be a positive"):
        RLSRefiner(0.0).fit(X, T)
    bad = T.clone()
    bad[0, 0] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        RLSRefiner(1.0).fit(X, bad)
    with pytest.raises(NotFittedError):
        RLSRefiner(1.0).predict(X)
    with pytest.raises(ValueError, match="X has 5 features, the model was fitted on 6"):
        RLSRefiner(1.0).fit(X, T).predict(torch.zeros(1, 5, dtype=torch.float64))
