"""Fixtures of the feature tests (helpers in feature_fixtures.py)."""

import pytest

from feature_fixtures import build_small_maskrcnn, synthetic_dataset


@pytest.fixture(scope="session")
def small_model():
    return build_small_maskrcnn()


@pytest.fixture(scope="session")
def dataset():
    return synthetic_dataset(4)
