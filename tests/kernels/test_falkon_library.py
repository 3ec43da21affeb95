"""The `falkon` library adapter against a fake library module that records its calls."""

import logging
import sys
import types

import pytest
import torch

from fastsegm.kernels import Falkon, FalkonOptions, GaussianKernel, LibraryFalkon, dump_estimator, make_backend


def fake_falkon_module(calls):
    """A stand-in for FalkonML/falkon with its API: it records the calls and solves the Nystrom
    system H alpha = K_Mn Y / n exactly (so predictions can be compared with the built-in solver)."""
    module = types.ModuleType("falkon")
    module.kernels = types.SimpleNamespace()
    module.center_selection = types.SimpleNamespace()

    class FalkonOptions:
        def __init__(self, **kwargs):
            calls["options"] = kwargs
            self.__dict__.update(kwargs)

    class GaussianKernelLib:
        def __init__(self, sigma, opt=None):
            calls["kernel"] = {"sigma": sigma, "opt": opt}
            self.sigma = sigma

        def __call__(self, A, B):
            return torch.exp(-torch.cdist(A, B) ** 2 / (2 * self.sigma ** 2))

    class FixedSelector:
        def __init__(self, centers, y_centers=None, idx_centers=None):
            calls["selector"] = {"centers": centers.clone(), "idx_centers": idx_centers.clone()}
            self.centers = centers

    class FalkonLib:
        def __init__(self, kernel, penalty, M, center_selection="uniform", maxiter=20, seed=None, options=None,
                     **kwargs):
            calls["falkon"] = {"kernel": kernel, "penalty": penalty, "M": M, "center_selection": center_selection,
                               "maxiter": maxiter, "seed": seed, "options": options}

        def fit(self, X, Y):
            calls["fit"] = {"X": X, "Y": Y, "model": self}
            spec = calls["falkon"]
            C = spec["center_selection"].centers
            knm, kmm = spec["kernel"](X, C), spec["kernel"](C, C)
            n = X.shape[0]
            hessian = knm.T @ knm / n + spec["penalty"] * kmm
            self.alpha_ = torch.linalg.solve(hessian, knm.T @ Y / n)
            self.ny_points_ = C
            return self

    module.FalkonOptions = FalkonOptions
    module.kernels.GaussianKernel = GaussianKernelLib
    module.center_selection.FixedSelector = FixedSelector
    module.Falkon = FalkonLib
    return module


@pytest.fixture
def calls(monkeypatch):
    recorded = {}
    monkeypatch.setitem(sys.modules, "falkon", fake_falkon_module(recorded))
    return recorded


@pytest.fixture
def data(generator, two_moons_like):
    return two_moons_like(300, 3, generator)


def test_argument_mapping(calls, data):
    X, y = data
    model = make_backend("falkon", kernel=GaussianKernel(1.5), penalty=1e-2, M=40, maxiter=15,
                         center_selection="balanced", seed=4, options=FalkonOptions(max_memory_bytes=1 << 28))
    assert isinstance(model, LibraryFalkon)
    model.fit(X, y)
    reference = Falkon(GaussianKernel(1.5), 1e-2, M=40, center_selection="balanced", seed=4).fit(X, y)
    assert calls["kernel"]["sigma"] == 1.5
    spec = calls["falkon"]
    assert spec["penalty"] == 1e-2 and spec["M"] == 40 and spec["maxiter"] == 15 and spec["seed"] == 4
    # The centres are ours (same selector, same seed), handed over through FixedSelector.
    assert torch.equal(calls["selector"]["centers"], reference.centers_)
    assert torch.equal(calls["selector"]["centers"], X[calls["selector"]["idx_centers"]])
    assert calls["options"]["use_cpu"] is True and calls["options"]["max_cpu_mem"] == float(1 << 28)
    assert calls["options"]["cg_tolerance"] == 1e-7 and calls["options"]["pc_epsilon_32"] == 1e-5
    assert calls["fit"]["Y"].shape == (300, 1)
    # The library's alpha is used as is; predictions agree with the built-in solver (same problem).
    assert torch.equal(model.alpha_, calls["fit"]["model"].alpha_.double())
    assert model.predict(X).shape == (300,)
    close = torch.linalg.norm(model.predict(X) - reference.predict(X)) / torch.linalg.norm(reference.predict(X))
    assert float(close) < 1e-3


def test_saved_library_model_loads_without_library(calls, data, monkeypatch):
    X, y = data
    model = LibraryFalkon(GaussianKernel(1.0), 1e-2, M=30, seed=0).fit(X, y)
    kind, params, state = dump_estimator(model)
    monkeypatch.setitem(sys.modules, "falkon", None)
    from fastsegm.kernels import load_estimator

    assert torch.equal(load_estimator(kind, params, state).predict(X), model.predict(X))


def test_auto_prefers_library_and_logs(calls, caplog):
    with caplog.at_level(logging.INFO, logger="fastsegm.kernels.falkon_library"):
        model = make_backend("auto", kernel=GaussianKernel(1.0), penalty=1e-3, M=10)
    assert isinstance(model, LibraryFalkon) and "falkon library" in caplog.text


def test_auto_falls_back_to_builtin_and_logs(monkeypatch, caplog):
    monkeypatch.setitem(sys.modules, "falkon", None)  # import falkon -> ImportError
    with caplog.at_level(logging.INFO, logger="fastsegm.kernels.falkon_library"):
        model = make_backend(kernel=GaussianKernel(1.0), penalty=1e-3, M=10)
    assert type(model) is Falkon and "built-in" in caplog.text
    assert type(make_backend("builtin", kernel=GaussianKernel(1.0), penalty=1e-3, M=10)) is Falkon
    with pytest.raises(ImportError, match="not installed"):
        make_backend("falkon", kernel=GaussianKernel(1.0), penalty=1e-3, M=10)
    with pytest.raises(ValueError, match="unknown FALKON backend"):
        make_backend("keops")
