"""Fixtures of the baselines tests: micro synthetic YCB-like data and a small random tiny_c4 file."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from baseline_fixtures import micro_ycbv_data, pretrained_file


@pytest.fixture(scope="session", autouse=True)
def one_thread():
    # Bit-exact comparisons (resume, first-step losses) need one fixed thread count, and the
    # machine is shared.
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


@pytest.fixture(scope="session")
def micro_data(tmp_path_factory) -> dict[str, Path]:
    return micro_ycbv_data(tmp_path_factory.mktemp("micro"))


@pytest.fixture(scope="session")
def pretrained(tmp_path_factory) -> Path:
    return pretrained_file(tmp_path_factory.mktemp("pretrained") / "pretrained.pt")
