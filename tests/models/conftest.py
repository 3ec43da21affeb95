"""Fixtures of the model tests (helpers live in model_fixtures.py)."""

from __future__ import annotations

import pytest
import torch

from model_fixtures import ShapesDataset


@pytest.fixture(scope="session")
def shapes() -> ShapesDataset:
    return ShapesDataset(12, seed=0)


@pytest.fixture(autouse=True)
def _one_thread():
    # Tests share two cores with other jobs; one thread also keeps results reproducible.
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
