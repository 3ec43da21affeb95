"""The random-init twin of a pre-trained model file (the control run of the protocols)."""

from __future__ import annotations

import pytest
import torch

from fastsegm.models.model_file import MODEL_PREFIX, save_model_file
from fastsegm.models.presets import build_from_record, load_pretrained, preset_record
from fastsegm.models.random_init import write_random_init
from model_fixtures import MICRO_OPTIONS


@pytest.fixture()
def pretrained(tmp_path):
    record = preset_record("tiny_c4", 4, MICRO_OPTIONS)
    torch.manual_seed(123)
    model, _ = build_from_record(record, "test")
    with torch.no_grad():  # "trained": weights no initialisation would give
        for parameter in model.parameters():
            parameter.add_(1.0)
    path = tmp_path / "pretrained.pt"
    save_model_file(path, "pretrained", {MODEL_PREFIX + k: v for k, v in model.state_dict().items()},
                    {"preset": record})
    return path


def test_twin_has_the_preset_and_fresh_seeded_weights(pretrained, tmp_path):
    state = torch.random.get_rng_state()
    first = write_random_init(pretrained, tmp_path / "a.pt", seed=0)
    assert torch.equal(torch.random.get_rng_state(), state)  # the caller's RNG is untouched
    write_random_init(pretrained, tmp_path / "b.pt", seed=0)
    write_random_init(pretrained, tmp_path / "c.pt", seed=1)
    original, _, _ = load_pretrained(pretrained)
    twin, _, metadata = load_pretrained(first)
    again, _, _ = load_pretrained(tmp_path / "b.pt")
    other, _, _ = load_pretrained(tmp_path / "c.pt")
    assert metadata["random_init"] is True and metadata["preset"]["options"] == MICRO_OPTIONS
    name = "backbone.stem.0.0.weight"
    weights = {n: dict(m.named_parameters())[name] for n, m in
               (("original", original), ("twin", twin), ("again", again), ("other", other))}
    assert torch.equal(weights["twin"], weights["again"])
    assert not torch.equal(weights["twin"], weights["other"])
    assert not torch.allclose(weights["twin"], weights["original"])


def test_a_file_that_is_not_a_pretrained_model_is_refused(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a model")
    with pytest.raises(ValueError, match="bad.pt"):
        write_random_init(bad, tmp_path / "twin.pt")
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        write_random_init(tmp_path / "missing.pt", tmp_path / "twin.pt")
