"""fastsegm.determinism.configure_torch: threads, deterministic algorithms, seeds; bad values named."""

from __future__ import annotations

import random

import numpy as np
import pytest
import torch
import torch.utils.deterministic

from fastsegm.determinism import configure_torch


@pytest.fixture(autouse=True)
def _restore_torch_state():
    # configure_torch changes process-wide settings; other tests must not inherit them from here.
    threads = torch.get_num_threads()
    deterministic = torch.are_deterministic_algorithms_enabled()
    warn_only = torch.is_deterministic_algorithms_warn_only_enabled()
    fill = torch.utils.deterministic.fill_uninitialized_memory
    benchmark = torch.backends.cudnn.benchmark
    yield
    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(deterministic, warn_only=warn_only)
    torch.utils.deterministic.fill_uninitialized_memory = fill
    torch.backends.cudnn.benchmark = benchmark


def _draws() -> tuple:
    return random.random(), float(np.random.rand()), float(torch.rand(()))


def test_threads_and_deterministic_mode_are_set():
    torch.use_deterministic_algorithms(False)
    configure_torch(threads=1)
    assert torch.get_num_threads() == 1
    assert torch.are_deterministic_algorithms_enabled()
    assert torch.is_deterministic_algorithms_warn_only_enabled()
    assert not torch.backends.cudnn.benchmark


def test_no_threads_keeps_torchs_choice():
    torch.set_num_threads(1)
    configure_torch()
    assert torch.get_num_threads() == 1


def test_a_seed_seeds_python_numpy_and_torch():
    configure_torch(seed=7)
    first = _draws()
    configure_torch(seed=7)
    assert _draws() == first
    configure_torch(seed=8)
    assert _draws() != first


def test_no_seed_leaves_the_generators_alone():
    configure_torch(seed=3)
    expected = _draws()
    configure_torch(seed=3)
    configure_torch()  # must not reseed: the next draws continue the seeded streams
    assert _draws() == expected


@pytest.mark.parametrize("kwargs, message", [
    ({"threads": 0}, "--threads must be >= 1, got 0"),
    ({"threads": -2}, "--threads must be >= 1, got -2"),
    ({"seed": -1}, "--seed must be >= 0, got -1"),
])
def test_bad_values_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        configure_torch(**kwargs)
