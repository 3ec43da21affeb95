"""Shared tiny, seeded data for the kernel tests."""

from __future__ import annotations

import math

import pytest
import torch


def _slow_gaussian_kernel(X, Y, sigma: float) -> torch.Tensor:
    """k(x, y) = exp(-||x - y||^2 / (2 sigma^2)) by explicit loops in float64: obviously correct."""
    rows = []
    for x in X.tolist():
        row = []
        for y in Y.tolist():
            squared = sum((a - b) ** 2 for a, b in zip(x, y))
            row.append(math.exp(-squared / (2.0 * sigma * sigma)))
        rows.append(row)
    return torch.tensor(rows, dtype=torch.float64)


@pytest.fixture
def generator() -> torch.Generator:
    return torch.Generator().manual_seed(1234)


def _two_moons_like(n: int, d: int, generator: torch.Generator, dtype=torch.float64):
    """Labels in {-1, +1} from a non-linear rule of the first two coordinates."""
    X = torch.randn(n, d, generator=generator, dtype=torch.float64)
    y = torch.where(torch.sin(2.0 * X[:, 0]) + 0.5 * X[:, 1] ** 2 - 0.5 > 0, 1.0, -1.0)
    return X.to(dtype), y.to(dtype)


@pytest.fixture
def slow_gaussian_kernel():
    """The loop reference kernel (a function)."""
    return _slow_gaussian_kernel


@pytest.fixture
def two_moons_like():
    """The non-linear toy problem (a function of n, d, generator, dtype)."""
    return _two_moons_like
