"""The micro-scale synthetic sets, written once per test session (about two seconds)."""

from __future__ import annotations

from pathlib import Path

import pytest

from fastsegm.data.synth import write_synthetic


@pytest.fixture(scope="session")
def micro_root(tmp_path_factory) -> Path:
    """Parent folder holding synth_feature, synth_ycbv and synth_ho3d at the micro scale, seed 0."""
    out = tmp_path_factory.mktemp("synth_micro")
    write_synthetic(out, scale="micro", seed=0, progress=False)
    return out
