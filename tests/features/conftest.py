"""Fixtures of the feature tests (helpers in feature_fixtures.py)."""

import pytest

from feature_fixtures import build_small_maskrcnn, synthetic_dataset


@pytest.fixture(scope="session")
def small_model():
    return build_small_maskrcnn()


@pytest.fixture(scope="session")
def dataset():
    return synthetic_dataset(4)


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """The tiny networks here gain nothing from threads, and lose a lot on a shared 2-core box."""
    import torch

    saved = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(saved)
