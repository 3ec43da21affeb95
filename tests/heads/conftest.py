"""Fixtures of the heads tests (helpers in tiny_heads_setup.py)."""

from __future__ import annotations

import pytest
import torch

from tiny_heads_setup import (SMALL_CONFIG, build_tiny_maskrcnn, make_training_set, network_training_set,
                              sample_images)


@pytest.fixture(scope="session")
def tiny_model():
    return build_tiny_maskrcnn()


@pytest.fixture(scope="session")
def training_set():
    return make_training_set()


@pytest.fixture(scope="session")
def fitted_modules():
    """Modules fitted on the tiny network's own features (of other images than the test ones)."""
    from fastsegm.heads import fit_online_modules

    torch.set_num_threads(1)
    model, taps = build_tiny_maskrcnn()
    return fit_online_modules(network_training_set(model, taps, sample_images(seed=1)), SMALL_CONFIG,
                              progress=False)
