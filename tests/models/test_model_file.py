"""Model files: round trip, damaged files, wrong kinds, no pickles, atomic writes."""

from __future__ import annotations

import pickle

import pytest
import torch

from fastsegm.models import ModelFile, load_model_file, save_model_file


def test_round_trip_keeps_tensors_metadata_and_shared_storage(tmp_path):
    weight = torch.randn(4, 3)
    tensors = {"model/a.weight": weight, "model/b.weight": weight, "model/big.row": torch.arange(100.0)[:5],
               "half": torch.ones(2, dtype=torch.float16), "step": torch.tensor(7)}
    metadata = {"config": {"lr": 0.002, "sizes": [16, 24]}, "seed": 3, "note": None}
    path = save_model_file(tmp_path / "sub" / "m.pt", "pretrained", tensors, metadata)
    loaded = load_model_file(path, expected_kind="pretrained")
    assert isinstance(loaded, ModelFile) and loaded.kind == "pretrained"
    assert loaded.metadata == metadata
    assert set(loaded.tensors) == set(tensors)
    for name, value in tensors.items():
        assert torch.equal(loaded.tensors[name], value) and loaded.tensors[name].dtype == value.dtype
    # Tied weights stay tied; a slice does not drag its 100-element storage along.
    assert loaded.tensors["model/a.weight"].data_ptr() == loaded.tensors["model/b.weight"].data_ptr()
    assert loaded.tensors["model/big.row"].untyped_storage().nbytes() == 5 * 4
    assert set(loaded.prefixed("model/")) == {"a.weight", "b.weight", "big.row"}
    assert load_model_file(path, expected_kind=("finetuned", "pretrained")).kind == "pretrained"
    assert not list((tmp_path / "sub").glob(".*tmp"))  # no temporary file left behind


def test_truncated_and_garbage_files_name_the_file(tmp_path):
    good = save_model_file(tmp_path / "good.pt", "kernel_heads", {"x": torch.zeros(1000)}, {})
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(ValueError, match="truncated.pt.*corrupt or truncated"):
        load_model_file(truncated)
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"\x00\x01 not a model" * 10)
    with pytest.raises(ValueError, match="garbage.pt"):
        load_model_file(garbage)
    with pytest.raises(FileNotFoundError, match="absent.pt"):
        load_model_file(tmp_path / "absent.pt")


def test_wrong_kind_unknown_kind_and_foreign_files_are_refused(tmp_path):
    path = save_model_file(tmp_path / "heads.pt", "kernel_heads", {}, {"a": 1})
    with pytest.raises(ValueError, match=r"heads.pt: holds a 'kernel_heads' model, expected 'pretrained'"):
        load_model_file(path, expected_kind="pretrained")
    with pytest.raises(ValueError, match="unknown model-file kind"):
        save_model_file(tmp_path / "x.pt", "checkpoint", {}, {})
    plain = tmp_path / "plain_state_dict.pth"
    torch.save({"conv.weight": torch.zeros(1)}, plain)
    with pytest.raises(ValueError, match="plain_state_dict.pth: not a fastsegm model file"):
        load_model_file(plain)
    newer = tmp_path / "newer.pt"
    torch.save({"format": "fastsegm-model-file", "version": 99, "kind": "pretrained",
                "metadata": "{}", "tensors": {}}, newer)
    with pytest.raises(ValueError, match="newer.pt: model-file format version 99"):
        load_model_file(newer)


class _Payload:
    """An arbitrary object: a pickle of it could run code on load."""

    def __reduce__(self):
        return (print, ("this ran at load time",))


def test_pickled_objects_are_refused(tmp_path):
    path = tmp_path / "evil.pt"
    torch.save({"format": "fastsegm-model-file", "version": 1, "kind": "pretrained",
                "metadata": "{}", "tensors": {}, "extra": _Payload()}, path, pickle_module=pickle)
    with pytest.raises(ValueError, match="evil.pt"):
        load_model_file(path)


def test_bad_inputs_to_save(tmp_path):
    with pytest.raises(ValueError, match="not JSON-serialisable"):
        save_model_file(tmp_path / "m.pt", "finetuned", {}, {"when": object()})
    with pytest.raises(ValueError, match="entry 'w' is ndarray"):
        import numpy as np

        save_model_file(tmp_path / "m.pt", "finetuned", {"w": np.zeros(2)}, {})
    assert not (tmp_path / "m.pt").exists()


def test_failed_write_keeps_the_previous_file(tmp_path, monkeypatch):
    path = save_model_file(tmp_path / "m.pt", "finetuned", {"w": torch.ones(3)}, {"v": 1})

    def crash(obj, target, *args, **kwargs):
        with open(target, "wb") as handle:
            handle.write(b"half")
        raise OSError("disk full")

    monkeypatch.setattr(torch, "save", crash)
    with pytest.raises(OSError, match="disk full"):
        save_model_file(path, "finetuned", {"w": torch.zeros(3)}, {"v": 2})
    monkeypatch.undo()
    loaded = load_model_file(path)
    assert loaded.metadata == {"v": 1} and torch.equal(loaded.tensors["w"], torch.ones(3))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.pt"]
