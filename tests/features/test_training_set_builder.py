"""Cache -> TrainingSet: re-sampling to smaller n_B, Stage-2 batches, shared buffer, norm sample."""

import pytest
import torch

from fastsegm.features.cache import load_cache
from fastsegm.features.extract import extract_features
from fastsegm.features.norm_sample import draw_norm_sample, spread_evenly
from fastsegm.features.training_set import ClassifierData
from fastsegm.features.training_set_builder import build_training_set, resample
from fastsegm.features.sampling import generator_for

N_B_MAX, BS = 4, 6  # quota ceil(24 / 4) = 6 per image


@pytest.fixture(scope="module")
def cache_dir(small_model, dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("cache")
    model, taps = small_model
    extract_features(model, taps, dataset, out, n_B_max=N_B_MAX, BS=BS, seed=2, float16=False,
                     progress=False)
    return out


def rows(tensor):
    return {tuple(r) for r in tensor.tolist()}


def all_negatives(data):
    return torch.cat(data.negative_batches) if data.negative_batches else torch.zeros(0, 1)


def test_stage2_batches_have_bs_rows(cache_dir):
    ts = build_training_set(cache_dir, n_B=3, BS=BS, seed=0)
    assert ts.meta["quota"] == 5 and ts.meta["n_B"] == 3 and ts.meta["shuffle"] is True
    for module in (ts.rpn, ts.detection):
        for data in module.classifiers.values():
            assert len(data.negative_batches) <= 3
            assert all(b.shape == (BS, module.feature_dim) for b in data.negative_batches[:-1])
            assert all(b.dtype == torch.float32 for b in data.negative_batches)
            assert data.reg_features.shape[0] == data.reg_targets.shape[0]
    # Detection pools hold 4 images x 5 = 20 >= 3 * 6 negatives per class: exactly n_B full batches.
    for data in ts.detection.classifiers.values():
        assert [b.shape[0] for b in data.negative_batches] == [BS] * 3
    assert set(ts.rpn.classifiers) <= set(range(15)) and set(ts.detection.classifiers) == {1, 2, 3}
    for data in ts.segmentation.classifiers.values():
        assert len(data.negative_batches) <= 1 and data.reg_features is None


def test_smaller_n_b_re_samples_a_subset(cache_dir):
    large = build_training_set(cache_dir, n_B=N_B_MAX, BS=BS, seed=7, shuffle=False)
    small = build_training_set(cache_dir, n_B=1, BS=BS, seed=7, shuffle=False)
    for name in ("rpn", "detection"):
        big, little = getattr(large, name).classifiers, getattr(small, name).classifiers
        assert set(little) == set(big)
        for key in big:
            assert rows(all_negatives(little[key])) <= rows(all_negatives(big[key]))
            assert torch.equal(little[key].positives, big[key].positives)  # positives uncapped


def test_resample_keeps_quota_per_group_in_stream_order():
    images = torch.tensor([0, 0, 0, 1, 1, 2, 0, 1])
    keys = torch.tensor([0, 0, 0, 0, 0, 0, 1, 1])
    kept, rank = resample(images, keys, 2, generator_for(0))
    assert [(int(keys[i]), int(images[i])) for i in kept] == [(0, 0), (0, 0), (0, 1), (0, 1), (0, 2),
                                                              (1, 0), (1, 1)]
    assert rank.tolist() == [0, 1, 0, 1, 0, 0, 0]


def test_shuffle_off_is_stream_order_and_on_is_a_permutation(cache_dir):
    _, t = load_cache(cache_dir)
    ordered = build_training_set(cache_dir, n_B=N_B_MAX, BS=BS, seed=1, shuffle=False)
    shuffled = build_training_set(cache_dir, n_B=N_B_MAX, BS=BS, seed=1, shuffle=True)
    image_of = {tuple(r): int(i) for r, i in zip(t["detection.features"].tolist(),
                                                  t["detection.row_image"].tolist())}
    for key, data in ordered.detection.classifiers.items():
        stream = all_negatives(data)
        images = [image_of[tuple(r)] for r in stream.tolist()]
        assert images == sorted(images)  # image by image
        assert rows(stream) == rows(all_negatives(shuffled.detection.classifiers[key]))
    assert ordered.meta["shuffle"] is False


def test_absent_classes_share_the_image_buffer(cache_dir, dataset):
    assert set(dataset[0].labels.tolist()) == {1}
    _, t = load_cache(cache_dir)
    ts = build_training_set(cache_dir, n_B=2, BS=BS, seed=3, shuffle=False)  # quota 3
    buffer = t["detection.features"][t["detection.buffer_row"][t["detection.row_image"][
        t["detection.buffer_row"].long()] == 0].long()]
    first = {c: all_negatives(ts.detection.classifiers[c])[:3] for c in (2, 3)}
    assert torch.equal(first[2], first[3])  # the same draw of image 0's buffer for both classes
    assert rows(first[2]) <= rows(buffer)


def test_norm_sample_proportions():
    def data(key, positives, batches):
        return ClassifierData(torch.full((positives, 2), float(key)),
                              [torch.full((n, 2), -float(key)) for n in batches])

    classifiers = {1: data(1, 5000, [2000, 2000]), 2: data(2, 5000, [2000]), 3: data(3, 100, [10]),
                   4: data(4, 0, [2000])}
    sample = draw_norm_sample(classifiers, 2, generator_for(0))
    assert sample.shape == (4000, 2)
    values = sample[:, 0]
    counts = {k: int((values == k).sum()) for k in (1, 2, 3)}
    assert counts == {1: 1550, 2: 1550, 3: 100}  # 3200 over the keys with positives, capped
    negative = values[values < 0]
    assert negative.numel() == 800
    # 10 from the short batch, 790 spread over the four batches of 2000.
    assert {k: int((negative == -k).sum()) for k in (1, 2, 3, 4)} == {1: 396, 2: 197, 3: 10, 4: 197}


def test_spread_evenly():
    assert spread_evenly([10, 10, 10], 9) == [3, 3, 3]
    assert spread_evenly([1, 10, 10], 9) == [1, 4, 4]
    assert spread_evenly([2, 3], 100) == [2, 3]
    assert sum(spread_evenly([7, 7, 7], 10)) == 10


def test_module_norm_samples(cache_dir):
    ts = build_training_set(cache_dir, n_B=2, BS=BS, seed=0)
    for module in (ts.rpn, ts.detection, ts.segmentation):
        positives = sum(d.positives.shape[0] for d in module.classifiers.values())
        negatives = sum(d.num_negatives for d in module.classifiers.values())
        expected = min(3200, positives) + min(800, negatives)
        assert module.norm_sample.shape == (expected, module.feature_dim)


def test_builder_errors(cache_dir, small_model, dataset, tmp_path):
    with pytest.raises(ValueError, match="extract again with a larger n_B_max"):
        build_training_set(cache_dir, n_B=N_B_MAX + 1, BS=BS)
    model, taps = small_model
    extract_features(model, taps, dataset, tmp_path, n_B_max=1, BS=4, seed=0, modules=("rpn",),
                     progress=False)
    with pytest.raises(ValueError, match="has no \\['detection'\\]"):
        build_training_set(tmp_path, n_B=1, BS=4, modules=("rpn", "detection"))
    only_rpn = build_training_set(tmp_path, n_B=1, BS=4)
    assert only_rpn.detection is None and only_rpn.segmentation is None and only_rpn.rpn is not None


def test_gt_positives_are_recorded_and_keep_the_regression_samples(cache_dir, small_model, dataset, tmp_path):
    """det_positives 'gt': each class's positives are its GT boxes; its regressors and negatives
    are those of the paper's IoU rule (cache_dir, same seed)."""
    model, taps = small_model
    manifest = extract_features(model, taps, dataset, tmp_path, n_B_max=N_B_MAX, BS=BS, seed=2,
                                float16=False, progress=False, modules=("detection",), det_positives="gt")
    assert manifest.config["det_positives"] == "gt"
    assert load_cache(cache_dir)[0].config["det_positives"] == "iou"
    by_gt = build_training_set(tmp_path, n_B=2, BS=BS, seed=0).detection.classifiers
    by_iou = build_training_set(cache_dir, n_B=2, BS=BS, seed=0).detection.classifiers
    labels = torch.cat([torch.as_tensor(dataset[i].labels).reshape(-1) for i in range(len(dataset))])
    assert set(by_gt) == set(by_iou)
    assert sum(d.positives.shape[0] for d in by_gt.values()) < sum(d.positives.shape[0] for d in by_iou.values())
    for c, data in by_gt.items():
        assert data.positives.shape[0] == int((labels == c).sum())
        assert rows(data.positives) <= rows(by_iou[c].positives)
        assert torch.equal(data.reg_features, by_iou[c].reg_features)
        assert torch.equal(data.reg_targets, by_iou[c].reg_targets)
        assert torch.equal(all_negatives(data), all_negatives(by_iou[c]))
    with pytest.raises(ValueError, match="det_positives must be one of"):
        extract_features(model, taps, dataset, tmp_path / "bad", n_B_max=1, BS=BS, seed=2, progress=False,
                         det_positives="GT")
