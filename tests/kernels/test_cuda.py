"""The same estimators on a GPU (skipped without one)."""

import pytest
import torch

from fastsegm.kernels import Falkon, FalkonOptions, GaussianKernel, dump_estimator, load_estimator

pytestmark = [pytest.mark.cuda, pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")]


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_cuda_matches_cpu(generator, two_moons_like, dtype):
    X, y = two_moons_like(1000, 8, generator, dtype=dtype)
    cpu = Falkon(GaussianKernel(2.0), 1e-2, M=100, seed=0).fit(X, y)
    gpu = Falkon(GaussianKernel(2.0), 1e-2, M=100, seed=0, options=FalkonOptions(device="cuda")).fit(X, y)
    assert gpu.centers_.is_cuda and gpu.alpha_.is_cuda and gpu.centers_.dtype == dtype
    scores = gpu.predict(X)
    assert scores.is_cuda
    tolerance = 1e-3 if dtype == torch.float32 else 1e-8
    assert float(torch.linalg.norm(scores.cpu() - cpu.predict(X)) / torch.linalg.norm(cpu.predict(X))) < tolerance


def test_cuda_data_and_roundtrip(generator, two_moons_like):
    X, y = two_moons_like(500, 4, generator, dtype=torch.float32)
    model = Falkon(GaussianKernel(1.0), 1e-2, M=50, seed=1).fit(X.cuda(), y.cuda())
    kind, params, state = dump_estimator(model)
    assert all(not t.is_cuda for t in state.values())
    loaded = load_estimator(kind, params, state)
    torch.testing.assert_close(loaded.predict(X.cuda()).cuda(), model.predict(X.cuda()), rtol=1e-4, atol=1e-5)
