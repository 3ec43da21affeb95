"""A small torchvision Mask R-CNN and synthetic samples, so the feature tests need no other package.

A plain module (not conftest) so test files can import it by a name no other test folder uses.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn
from torchvision.models.detection import MaskRCNN
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor, TwoMLPHead
from torchvision.models.detection.mask_rcnn import MaskRCNNHeads, MaskRCNNPredictor
from torchvision.ops import MultiScaleRoIAlign

from fastsegm.data.sample import Sample, boxes_from_masks
from fastsegm.models.taps import FeatureTaps

NUM_CLASSES = 3  # target classes 1..3


def build_small_maskrcnn(seed: int = 0, channels: int = 16) -> tuple[MaskRCNN, FeatureTaps]:
    """2-conv stride-4 backbone, 15 anchors at one level, MLP box head, 7x7 -> 14x14 mask head."""
    torch.manual_seed(seed)
    backbone = nn.Sequential(nn.Conv2d(3, channels, 3, stride=2, padding=1), nn.ReLU(),
                             nn.Conv2d(channels, channels, 3, stride=2, padding=1), nn.ReLU())
    backbone.out_channels = channels
    model = MaskRCNN(
        backbone, num_classes=None, min_size=64, max_size=96,
        rpn_anchor_generator=AnchorGenerator(((8, 12, 16, 24, 32),), ((0.5, 1.0, 2.0),)),
        box_roi_pool=MultiScaleRoIAlign(["0"], output_size=7, sampling_ratio=2),
        box_head=TwoMLPHead(channels * 49, 32),
        box_predictor=FastRCNNPredictor(32, NUM_CLASSES + 1),
        mask_roi_pool=MultiScaleRoIAlign(["0"], output_size=7, sampling_ratio=2),
        mask_head=MaskRCNNHeads(channels, [channels], 1),
        mask_predictor=MaskRCNNPredictor(channels, 8, NUM_CLASSES + 1),
    )
    return model, FeatureTaps(num_anchor_types=15, num_levels=1)


def synthetic_sample(index: int, rng: np.random.Generator, height: int = 48, width: int = 64) -> Sample:
    """An image with 1-3 rectangular / elliptic objects of classes 1..3 (image 0 has class 1 only)."""
    image = rng.integers(0, 256, size=(height, width, 3), dtype=np.uint8)
    count = 1 if index == 0 else int(rng.integers(1, 4))
    masks = np.zeros((count, height, width), dtype=np.uint8)
    labels = np.zeros(count, dtype=np.int64)
    yy, xx = np.mgrid[:height, :width]
    for g in range(count):
        h, w = int(rng.integers(10, 30)), int(rng.integers(10, 40))
        y0, x0 = int(rng.integers(0, height - h)), int(rng.integers(0, width - w))
        if g % 2:
            cy, cx = y0 + h / 2, x0 + w / 2
            masks[g] = (((yy - cy) / (h / 2)) ** 2 + ((xx - cx) / (w / 2)) ** 2 <= 1).astype(np.uint8)
        else:
            masks[g, y0:y0 + h, x0:x0 + w] = 1
        labels[g] = 1 if index == 0 else int(rng.integers(1, NUM_CLASSES + 1))
        image[masks[g] > 0] = (60 * labels[g], 255 - 60 * labels[g], 128)
    return Sample(image=image, boxes=boxes_from_masks(masks), labels=labels, masks=masks,
                  image_id=index + 1, file_name=f"img{index:03d}", source=f"synthetic/img{index:03d}.png")


class ListDataset(torch.utils.data.Dataset):
    def __init__(self, samples):
        self.samples = list(samples)

    def __len__(self):
        return len(self.samples)

    def __getitem__(self, index):
        return self.samples[index]


def synthetic_dataset(n: int = 4, seed: int = 0) -> ListDataset:
    rng = np.random.default_rng(seed)
    return ListDataset(synthetic_sample(i, rng) for i in range(n))
