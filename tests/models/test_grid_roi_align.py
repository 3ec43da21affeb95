"""GridRoIAlign gives torchvision's RoIAlign (one sample per bin) values, and gradients."""

from __future__ import annotations

import pytest
import torch
from torchvision.ops import roi_align

from fastsegm.models.grid_roi_align import GridRoIAlign, grid_roi_align


def _boxes(generator, n, width, height):
    xy = torch.rand(n, 2, generator=generator) * torch.tensor([width - 12.0, height - 12.0])
    size = 2 + torch.rand(n, 2, generator=generator) * 40
    x2y2 = torch.minimum(xy + size, torch.tensor([float(width), float(height)]))
    return torch.cat([xy, x2y2], dim=1)


@pytest.mark.parametrize("output_size", [7, 8, 14])
def test_matches_torchvision_roi_align_inside_the_image(output_size):
    generator = torch.Generator().manual_seed(0)
    features = torch.randn(2, 5, 15, 20, generator=generator)
    boxes = [_boxes(generator, 9, 160, 120), _boxes(generator, 4, 160, 120)]
    expected = roi_align(features, boxes, output_size, spatial_scale=1 / 8, sampling_ratio=1, aligned=False)
    got = grid_roi_align(features, boxes, output_size, 1 / 8)
    assert got.shape == (13, 5, output_size, output_size)
    torch.testing.assert_close(got, expected, atol=1e-5, rtol=1e-5)


def test_gradients_match_and_empty_images_are_fine():
    generator = torch.Generator().manual_seed(1)
    features = torch.randn(2, 3, 15, 20, generator=generator)
    boxes = [_boxes(generator, 6, 160, 120), torch.zeros(0, 4)]
    weights = torch.randn(6, 3, 8, 8, generator=generator)
    grads = []
    for pool in (lambda f: grid_roi_align(f, boxes, 8, 1 / 8),
                 lambda f: roi_align(f, boxes, 8, 1 / 8, sampling_ratio=1, aligned=False)):
        f = features.clone().requires_grad_(True)
        (pool(f) * weights).sum().backward()
        grads.append(f.grad)
    torch.testing.assert_close(grads[0], grads[1], atol=1e-5, rtol=1e-5)
    assert grads[0][1].abs().sum() == 0  # the image without boxes gets no gradient


def test_module_interface_and_bad_batch():
    pool = GridRoIAlign("0", 8, stride=8)
    out = pool({"0": torch.ones(1, 4, 15, 20)}, [torch.tensor([[0.0, 0, 40, 40]])], [(120, 160)])
    assert out.shape == (1, 4, 8, 8) and torch.allclose(out, torch.ones_like(out))
    with pytest.raises(ValueError, match="2 box lists for a batch of 1"):
        grid_roi_align(torch.ones(1, 4, 15, 20), [torch.zeros(0, 4)] * 2, 8, 1 / 8)


def test_boxes_beyond_the_map_take_the_border_values():
    features = torch.randn(1, 4, 15, 20, generator=torch.Generator().manual_seed(2))
    # Wholly past the bottom-right corner: every bin holds the corner pixel.
    got = grid_roi_align(features, [torch.tensor([[170.0, 130, 190, 140]])], 7, 1 / 8)
    torch.testing.assert_close(got[0], features[0, :, -1:, -1:].expand(4, 7, 7))
