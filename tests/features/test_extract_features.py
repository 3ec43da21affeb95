"""The feature pass on a small torchvision Mask R-CNN: what is stored, quotas, determinism, errors."""

import numpy as np
import pytest
import torch

from fastsegm.data.sample import Sample
from fastsegm.features.cache import load_cache
from fastsegm.features.extract import extract_features, negative_quota
from fastsegm.features.mask_pixels import mask_targets
from fastsegm.features.network_pass import NetworkPass, frozen
from fastsegm.models import presets

from feature_fixtures import ListDataset, build_small_maskrcnn, synthetic_dataset

N_B_MAX, BS, SEED = 3, 10, 1
QUOTA = 8  # ceil(3 * 10 / 4)


def extract(model_taps, dataset, out, **options):
    model, taps = model_taps
    settings = dict(n_B_max=N_B_MAX, BS=BS, seed=SEED, shard_size=2, progress=False)
    settings.update(options)
    return extract_features(model, taps, dataset, out, **settings)


@pytest.fixture(scope="module")
def cache32(small_model, dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("cache32")
    manifest = extract(small_model, dataset, out, float16=False)
    return manifest, load_cache(out)[1]


def test_quota_is_ceil_of_n_b_bs_over_images():
    assert negative_quota(3, 10, 4) == QUOTA
    assert negative_quota(10, 2000, 11320) == 2
    assert negative_quota(15, 2000, 20156) == 2
    with pytest.raises(ValueError):
        negative_quota(0, 2000, 10)


def test_manifest_records_counts_timing_and_classes(cache32):
    manifest, tensors = cache32
    assert manifest.complete and manifest.quota == QUOTA and len(manifest.shards) == 2
    assert manifest.classes == [1, 2, 3]
    assert manifest.timing["phase"] == "extraction" and manifest.timing["n_images"] == 4
    assert manifest.timing["seconds"] > 0
    from fastsegm.timing import PhaseTimer

    timer = PhaseTimer()
    manifest.add_timing(timer)
    assert timer.seconds == {"extraction": manifest.timing["seconds"]} and timer.n_images["extraction"] == 4
    for name, entry in manifest.tensors.items():
        assert entry["shape"] == list(tensors[name].shape), name
        assert entry["dtype"] == str(tensors[name].dtype).replace("torch.", "")
    assert tensors["rpn.features"].dtype == torch.float32


def test_stored_features_are_the_network_features(small_model, dataset, cache32):
    _, t = cache32
    model, taps = small_model
    npass = NetworkPass(model, taps)
    with frozen(model):
        for index in range(len(dataset)):
            image, target = dataset[index].to_torchvision()
            image_list, gt = npass.prepare([image], [target["boxes"]])
            features = npass.backbone(image_list)
            f_r = model.rpn.head.conv(features["0"])[0].flatten(1).T
            mine = t["rpn.row_image"] == index
            assert torch.allclose(t["rpn.features"][mine], f_r[t["rpn.location"][mine].long()], atol=1e-5)
            mine = t["detection.row_image"] == index
            stored = t["detection.box"][mine]
            heads = model.roi_heads
            direct = heads.box_head(heads.box_roi_pool(features, [stored], image_list.image_sizes))
            assert torch.allclose(t["detection.features"][mine], direct, atol=1e-5)
            # RoIs are the network's test-mode proposals plus the GT boxes mapped into the resized frame.
            proposals = model.rpn(image_list, features)[0][0]
            (height, width), sample = image_list.image_sizes[0], dataset[index]
            scale = torch.tensor([width / sample.width, height / sample.height] * 2)
            candidates = torch.cat([proposals, torch.as_tensor(sample.boxes) * scale])
            assert all((candidates - box).abs().sum(1).min() < 1e-3 for box in stored)
            assert all((stored - box).abs().sum(1).min() < 1e-3 for box in candidates[-len(sample.boxes):])
            f_s = npass.mask_features(features, gt, image_list.image_sizes)
            mine = t["segmentation.row_image"] == index
            instance, pixel = t["segmentation.instance"][mine].long(), t["segmentation.pixel"][mine].long()
            assert torch.allclose(t["segmentation.features"][mine], f_s.flatten(2)[instance, :, pixel], atol=1e-5)
            sample = dataset[index]
            targets = mask_targets(torch.as_tensor(sample.masks), torch.as_tensor(sample.boxes), f_s.shape[-1])
            assert torch.equal(targets.flatten(1)[instance, pixel], t["segmentation.positive"][mine])


def test_sampling_quotas(cache32, dataset):
    _, t = cache32
    image = t["rpn.row_image"].long()
    groups = image[t["rpn.neg_row"].long()] * 15 + t["rpn.neg_type"].long()
    per_group = torch.bincount(groups)
    assert per_group.max() == QUOTA
    positives = torch.bincount(image[t["rpn.pos_row"].long()], minlength=4)
    assert all(positives[i] >= len(dataset[i].labels) for i in range(4))  # best anchor per GT
    det_image = t["detection.row_image"].long()
    groups = det_image[t["detection.neg_row"].long()] * 4 + t["detection.neg_class"].long()
    assert torch.bincount(groups).max() <= QUOTA
    assert torch.bincount(det_image[t["detection.buffer_row"].long()]).tolist() == [QUOTA] * 4
    for i in range(4):  # only classes present in the image get class negatives
        present = set(dataset[i].labels.tolist())
        classes = set(t["detection.neg_class"][det_image[t["detection.neg_row"].long()] == i].tolist())
        assert classes <= present
    seg_instance = t["segmentation.row_image"].long() * 10 + t["segmentation.instance"].long()
    for key in seg_instance.unique().tolist():
        i, g = divmod(key, 10)
        mask = mask_targets(torch.as_tensor(dataset[i].masks[g:g + 1]),
                            torch.as_tensor(dataset[i].boxes[g:g + 1]), 14)
        positive = t["segmentation.positive"][seg_instance == key]
        assert int(positive.sum()) == int(0.3 * int(mask.sum()) + 1e-9)
        assert int((~positive).sum()) == int(0.3 * (196 - int(mask.sum())) + 1e-9)


def test_float16_cache_round_trip(small_model, dataset, cache32, tmp_path):
    extract(small_model, dataset, tmp_path)
    manifest, t16 = load_cache(tmp_path)
    _, t32 = cache32
    assert manifest.config["float16"] is True
    for name, value in t32.items():
        if name.endswith(".features"):
            assert t16[name].dtype == torch.float16
            assert torch.allclose(t16[name].float(), value, rtol=2e-3, atol=1e-3)
        else:
            assert torch.equal(t16[name], value), name
    assert manifest.total_bytes < sum(s["bytes"] for s in cache32[0].shards)


def test_deterministic_for_a_seed(small_model, dataset, cache32, tmp_path):
    extract(small_model, dataset, tmp_path / "same", float16=False)
    _, again = load_cache(tmp_path / "same")
    for name, value in cache32[1].items():
        assert torch.equal(again[name], value), name
    extract(small_model, dataset, tmp_path / "other", float16=False, seed=SEED + 1)
    _, other = load_cache(tmp_path / "other")
    assert not torch.equal(other["rpn.neg_row"], cache32[1]["rpn.neg_row"])


def test_batching_does_not_change_the_samples(small_model, dataset, cache32, tmp_path):
    extract(small_model, dataset, tmp_path, float16=False, batch_size=2)
    _, batched = load_cache(tmp_path)
    for name in ("rpn.neg_row", "rpn.neg_type", "detection.buffer_row", "segmentation.instance"):
        assert torch.equal(batched[name], cache32[1][name]), name  # same-size images: no padding


def test_module_subset_restores_the_model(small_model, dataset, tmp_path):
    model, _ = small_model
    model.train()
    before = (dict(model.rpn._post_nms_top_n), model.rpn.nms_thresh)
    manifest = extract(small_model, dataset, tmp_path, modules=("rpn",))
    _, tensors = load_cache(tmp_path)
    assert manifest.config["modules"] == ["rpn"] and manifest.config["proposals"] is None
    assert not any(k.startswith(("detection.", "segmentation.")) for k in tensors)
    assert model.training and (dict(model.rpn._post_nms_top_n), model.rpn.nms_thresh) == before
    model.eval()


@pytest.mark.parametrize("options, message", [
    ({"n_B_max": 0}, "n_B"),
    ({"modules": ("rpn", "mask")}, "modules"),
    ({"proposals": "random"}, "proposals"),
    ({"r": 0.0}, "pixel fraction"),
    ({"classes": [1, 2]}, "img"),
])
def test_bad_arguments(small_model, dataset, tmp_path, options, message):
    with pytest.raises(ValueError, match=message):
        extract(small_model, dataset, tmp_path, **options)


def test_bad_sample_is_named(small_model, tmp_path):
    good = synthetic_dataset(2)
    bad = good[1]
    bad = Sample(bad.image, bad.boxes, np.zeros_like(bad.labels), bad.masks, bad.image_id,
                 bad.file_name, "broken/frame.png")
    with pytest.raises(ValueError, match="broken/frame.png"):
        extract(small_model, ListDataset([good[0], bad]), tmp_path)
    with pytest.raises(ValueError, match="empty"):
        extract(small_model, ListDataset([]), tmp_path)


def test_float16_overflow_is_refused(dataset, tmp_path):
    model, taps = build_small_maskrcnn(seed=3)
    with torch.no_grad():
        model.roi_heads.box_head.fc7.weight.mul_(1e6)
    with pytest.raises(ValueError, match="float16"):
        extract((model, taps), dataset, tmp_path)


def test_tiny_c4_preset(dataset, tmp_path):
    torch.manual_seed(0)
    model, taps = presets.build_preset("tiny_c4", num_classes=4)
    manifest = extract((model, taps), ListDataset([dataset[0], dataset[1]]), tmp_path)
    _, t = load_cache(tmp_path)
    assert manifest.complete
    assert t["rpn.features"].shape[1] == model.backbone.out_channels
    assert t["detection.features"].shape[0] > 0 and t["segmentation.features"].shape[0] > 0
    assert int(t["rpn.neg_type"].max()) < taps.anchor_types_total


def test_second_pass_uses_whatever_rpn_is_installed(small_model, dataset, cache32, tmp_path):
    import copy

    model, taps = copy.deepcopy(small_model[0]), small_model[1]
    with torch.no_grad():  # another "On-line RPN": other objectness and deltas, same F_r conv
        model.rpn.head.cls_logits.weight.normal_(0, 1.0)
        model.rpn.head.bbox_pred.weight.zero_()
    manifest = extract((model, taps), dataset, tmp_path, float16=False,
                       modules=("detection", "segmentation"), proposals="online", phase="extraction_serial")
    _, t = load_cache(tmp_path)
    assert manifest.config["proposals"] == "online" and manifest.timing["phase"] == "extraction_serial"
    assert "rpn.features" not in t
    assert not torch.equal(t["detection.box"], cache32[1]["detection.box"])
    assert torch.equal(t["segmentation.features"], cache32[1]["segmentation.features"])
