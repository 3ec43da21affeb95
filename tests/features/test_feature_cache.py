"""The on-disk cache: shards + manifest, resume after an interruption, corrupt / mismatched caches."""

import json

import pytest
import torch

import fastsegm.features.extract as extract_module
from fastsegm.features.cache import MANIFEST_NAME, CacheManifest, concat_records, load_cache
from fastsegm.features.extract import extract_features


def extract(model_taps, dataset, out, **options):
    model, taps = model_taps
    settings = dict(n_B_max=3, BS=10, seed=5, shard_size=1, progress=False)
    settings.update(options)
    return extract_features(model, taps, dataset, out, **settings)


def test_concat_records_shifts_row_indices():
    a = {"rpn.features": torch.zeros(2, 3), "rpn.pos_row": torch.tensor([1]), "gt.label": torch.tensor([4])}
    b = {"rpn.features": torch.ones(3, 3), "rpn.pos_row": torch.tensor([0, 2]), "gt.label": torch.tensor([5])}
    joined = concat_records([a, b])
    assert joined["rpn.pos_row"].tolist() == [1, 2, 4]
    assert joined["rpn.features"].shape == (5, 3) and joined["gt.label"].tolist() == [4, 5]


def test_interrupted_extraction_resumes_from_the_last_complete_shard(small_model, dataset, tmp_path,
                                                                      monkeypatch):
    reference = tmp_path / "reference"
    extract(small_model, dataset, reference)
    real_write = extract_module.write_shard
    calls = []

    def write_then_fail(directory, index, tensors):
        calls.append(index)
        if len(calls) == 3:
            raise KeyboardInterrupt("simulated kill while shard 2 is written")
        return real_write(directory, index, tensors)

    resumed = tmp_path / "resumed"
    monkeypatch.setattr(extract_module, "write_shard", write_then_fail)
    with pytest.raises(KeyboardInterrupt):
        extract(small_model, dataset, resumed)
    partial = CacheManifest.load(resumed)
    assert not partial.complete and partial.images_done == 2 and len(partial.shards) == 2
    with pytest.raises(ValueError, match="incomplete"):
        load_cache(resumed)
    monkeypatch.setattr(extract_module, "write_shard", real_write)
    written = []
    monkeypatch.setattr(extract_module, "write_shard",
                        lambda d, i, t: written.append(i) or real_write(d, i, t))
    manifest = extract(small_model, dataset, resumed)
    assert written == [2, 3]  # only the missing shards were extracted
    assert manifest.complete and manifest.timing["n_images"] == 4
    _, a = load_cache(reference)
    _, b = load_cache(resumed)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    # A complete cache with the same config is reused as it is.
    written.clear()
    extract(small_model, dataset, resumed)
    assert written == []


def test_corrupt_shard_is_detected_and_named(small_model, dataset, tmp_path):
    extract(small_model, dataset, tmp_path)
    shard = tmp_path / "shard_00001.pt"
    data = bytearray(shard.read_bytes())
    data[len(data) // 2] ^= 0xFF
    shard.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="shard_00001.pt is corrupt"):
        load_cache(tmp_path)
    with pytest.raises(ValueError, match="shard_00001.pt is corrupt"):
        extract(small_model, dataset, tmp_path)  # resuming checks the shards it would keep
    (tmp_path / "shard_00002.pt").unlink()
    with pytest.raises(ValueError, match="shard_00002.pt .* is missing"):
        load_cache(tmp_path, verify=False)


def test_config_mismatch_is_detected_and_named(small_model, dataset, tmp_path):
    extract(small_model, dataset, tmp_path)
    with pytest.raises(ValueError, match=r"another configuration \(seed: 5 in the cache, 6 requested"):
        extract(small_model, dataset, tmp_path, seed=6)
    with pytest.raises(ValueError, match="n_B_max"):
        extract(small_model, dataset, tmp_path, n_B_max=4)
    # Starting over is explicit.
    manifest = extract(small_model, dataset, tmp_path, seed=6, resume=False)
    assert manifest.config["seed"] == 6 and manifest.complete


def test_model_weights_are_part_of_the_config(small_model, dataset, tmp_path):
    from feature_fixtures import build_small_maskrcnn

    extract(small_model, dataset, tmp_path)
    with pytest.raises(ValueError, match="model_sha256"):
        extract(build_small_maskrcnn(seed=9), dataset, tmp_path)


def test_bad_manifest_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="no manifest.json"):
        load_cache(tmp_path)
    (tmp_path / MANIFEST_NAME).write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_cache(tmp_path)
    (tmp_path / MANIFEST_NAME).write_text(json.dumps({"format": "other", "version": 1}))
    with pytest.raises(ValueError, match="format 'other'"):
        load_cache(tmp_path)


def test_shards_load_without_pickles(small_model, dataset, tmp_path):
    extract(small_model, dataset, tmp_path)
    tensors = torch.load(tmp_path / "shard_00000.pt", weights_only=True)
    assert all(isinstance(v, torch.Tensor) for v in tensors.values())
    manifest = json.loads((tmp_path / MANIFEST_NAME).read_text())
    record = manifest["shards"][0]
    assert record["images"] == [0, 1] and len(record["sha256"]) == 64
    assert record["rows"]["rpn.features"] == tensors["rpn.features"].shape[0]
