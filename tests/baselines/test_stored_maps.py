"""The store-features baseline's stored maps: what the heads get back equals a fresh backbone pass."""

from __future__ import annotations

import torch

from baseline_fixtures import TARGET_CLASSES, train_split


def test_stored_maps_equal_the_backbone_pass_in_memory_and_on_disk(micro_data, pretrained, tmp_path):
    from fastsegm.baselines import StoredMaps, build_target_model
    from fastsegm.baselines.training_step import backbone_maps, transformed_batch
    from fastsegm.models.pretrain_data import training_pair

    model, _, _ = build_target_model(pretrained, TARGET_CLASSES, seed=0)
    model.eval()
    dataset = train_split(micro_data)
    device = torch.device("cpu")
    in_memory = StoredMaps().build(model, dataset, device, progress=False, indices=[0, 3])
    on_disk = StoredMaps(directory=tmp_path / "maps").build(model, dataset, device, progress=False, indices=[0, 3])
    half = StoredMaps(dtype="float16").build(model, dataset, device, progress=False, indices=[3])
    assert sorted(p.name for p in (tmp_path / "maps").iterdir()) == ["maps_0000000.pt", "maps_0000003.pt"]
    assert in_memory.num_images_ == 2 and half.bytes_ * 4 == in_memory.bytes_  # 1 image at half the bytes

    image, target = training_pair(dataset[3], False, device)
    with torch.no_grad():
        image_list, targets = transformed_batch(model, [image], [target])
        fresh = backbone_maps(model, image_list, trainable=False)
    for store in (in_memory, on_disk):
        stored_list, maps, stored_targets = store.batch([3], device)
        assert stored_list.image_sizes == image_list.image_sizes
        assert stored_list.tensors.shape == image_list.tensors.shape
        assert list(maps) == list(fresh) and torch.equal(maps["0"], fresh["0"])
        assert torch.equal(stored_targets[0]["boxes"], targets[0]["boxes"])
        assert torch.equal(stored_targets[0]["masks"], targets[0]["masks"])
    _, half_maps, _ = half.batch([3], device)
    assert half_maps["0"].dtype == torch.float32
    assert torch.allclose(half_maps["0"], fresh["0"], rtol=1e-2, atol=1e-2)
