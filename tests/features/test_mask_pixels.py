"""Mask targets on the s x s grid and the floor(r * count) pixel sampling of F_s
(docs/method.md#sampling)."""

import torch

from fastsegm.features.mask_pixels import gather_pixel_features, mask_targets, sample_mask_pixels
from fastsegm.features.sampling import generator_for


def test_mask_targets_crop_and_resize():
    masks = torch.zeros(2, 30, 40, dtype=torch.uint8)
    masks[0, 5:25, 10:30] = 1            # fills its box: all pixels positive
    masks[1, 0:20, 0:10] = 1             # left half of a 20x20 box
    boxes = torch.tensor([[10, 5, 30, 25], [0, 0, 20, 20]], dtype=torch.float32)
    targets = mask_targets(masks, boxes, 4)
    assert targets[0].all()
    assert targets[1].tolist() == [[True, True, False, False]] * 4


def test_pixel_sampling_keeps_floor_r_count_per_instance_without_replacement():
    targets = torch.zeros(3, 14, 14, dtype=torch.bool)
    targets[0, :5, :] = True          # 70 positives, 126 negatives
    targets[1] = True                 # 196 positives, no negatives
    targets[2, 0, :3] = True          # 3 positives (floor(0.9) = 0), 193 negatives
    samples = sample_mask_pixels(targets, 0.3, generator_for(0))
    for g, (pos, neg) in enumerate([(21, 37), (58, 0), (0, 57)]):
        mine = samples.instance == g
        assert int((mine & samples.positive).sum()) == pos
        assert int((mine & ~samples.positive).sum()) == neg
        assert samples.pixel[mine].unique().numel() == int(mine.sum())  # without replacement
    flat = targets.reshape(3, -1)
    assert torch.equal(flat[samples.instance, samples.pixel], samples.positive)


def test_gather_pixel_features():
    features = torch.arange(2 * 3 * 4 * 4, dtype=torch.float32).reshape(2, 3, 4, 4)
    targets = torch.ones(2, 4, 4, dtype=torch.bool)
    samples = sample_mask_pixels(targets, 0.5, generator_for(2))
    picked = gather_pixel_features(features, samples)
    assert picked.shape == (16, 3)
    for row, (g, p) in enumerate(zip(samples.instance.tolist(), samples.pixel.tolist())):
        assert torch.equal(picked[row], features[g, :, p // 4, p % 4])
