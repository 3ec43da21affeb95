"""Helpers of the heads tests: a tiny torchvision Mask R-CNN and hand-made training sets."""

from __future__ import annotations

import torch
from torch import nn
from torchvision.models.detection import MaskRCNN
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor, TwoMLPHead
from torchvision.models.detection.mask_rcnn import MaskRCNNHeads, MaskRCNNPredictor
from torchvision.ops import MultiScaleRoIAlign

from fastsegm.features.training_set import ClassifierData, ModuleData, TrainingSet
from fastsegm.models.taps import FeatureTaps

C_R, C_D, C_S = 16, 32, 8  # F_r, F_d, F_s widths of the tiny model
NUM_CLASSES = 4            # background + 3 target classes


def build_tiny_maskrcnn(seed: int = 0) -> tuple[MaskRCNN, FeatureTaps]:
    """Randomly initialised stride-16 Mask R-CNN: 15 anchor types at one level, images ~64 px."""
    torch.manual_seed(seed)
    layers = []
    channels = 3
    for _ in range(4):
        layers += [nn.Conv2d(channels, C_R, 3, stride=2, padding=1), nn.ReLU()]
        channels = C_R
    backbone = nn.Sequential(*layers)
    backbone.out_channels = C_R
    model = MaskRCNN(
        backbone, num_classes=None, min_size=64, max_size=96,
        rpn_anchor_generator=AnchorGenerator(((8, 16, 32, 48, 64),), ((0.5, 1.0, 2.0),)),
        box_roi_pool=MultiScaleRoIAlign(["0"], output_size=7, sampling_ratio=2),
        box_head=TwoMLPHead(C_R * 7 * 7, C_D),
        box_predictor=FastRCNNPredictor(C_D, NUM_CLASSES),
        mask_roi_pool=MultiScaleRoIAlign(["0"], output_size=14, sampling_ratio=2),
        mask_head=MaskRCNNHeads(C_R, (C_R,), 1),
        mask_predictor=MaskRCNNPredictor(C_R, C_S, NUM_CLASSES),
    )
    return model.eval(), FeatureTaps(num_anchor_types=15, num_levels=1)


def _cluster(centre: torch.Tensor, n: int, generator: torch.Generator, spread: float = 0.3) -> torch.Tensor:
    return centre + spread * torch.randn(n, centre.numel(), generator=generator)


def separable_module(name: str, dim: int, keys_with_positives, keys_without_positives=(),
                     n_pos: int = 30, n_batches: int = 3, batch_size: int = 40, regression: bool = True,
                     seed: int = 0) -> ModuleData:
    """Per key a tight positive cluster around its own centre; negatives from a broad cloud.

    Keys in `keys_without_positives` get negatives (and no positives, no regression samples).
    """
    generator = torch.Generator().manual_seed(seed)
    classifiers = {}
    for key in keys_with_positives:
        centre = 3.0 * torch.randn(dim, generator=generator)
        positives = _cluster(centre, n_pos, generator)
        batches = [torch.randn(batch_size, dim, generator=generator) for _ in range(n_batches)]
        reg_features = positives if regression else None
        reg_targets = 0.1 * torch.randn(n_pos, 4, generator=generator) if regression else None
        classifiers[key] = ClassifierData(positives, batches, reg_features, reg_targets)
    for key in keys_without_positives:
        batches = [torch.randn(batch_size, dim, generator=generator) for _ in range(n_batches)]
        classifiers[key] = ClassifierData(torch.zeros(0, dim), batches,
                                          torch.zeros(0, dim) if regression else None,
                                          torch.zeros(0, 4) if regression else None)
    pooled = torch.cat([torch.cat([c.positives, *c.negative_batches]) for c in classifiers.values()])
    norm_sample = pooled[torch.randperm(pooled.shape[0], generator=generator)[:400]]
    return ModuleData(name=name, classifiers=classifiers, norm_sample=norm_sample, feature_dim=dim)


def make_training_set(with_rpn: bool = True, seed: int = 0) -> TrainingSet:
    """RPN: anchor types 0..11 with positives, 12 without, 13-14 absent. Detection: classes 1, 2
    with positives, 3 without. Segmentation: classes 1, 2 (3 absent)."""
    rpn = separable_module("rpn", C_R, range(12), (12,), seed=seed) if with_rpn else None
    detection = separable_module("detection", C_D, (1, 2), (3,), seed=seed + 1)
    segmentation = separable_module("segmentation", C_S, (1, 2), (), n_batches=1, batch_size=60,
                                    regression=False, seed=seed + 2)
    return TrainingSet(rpn=rpn, detection=detection, segmentation=segmentation,
                       meta={"n_B": 3, "BS": 40, "seed": seed, "num_images": 5, "shuffle": True})


def _module_from_pool(name: str, pool: torch.Tensor, keys_with_positives, keys_without_positives=(),
                      n_pos: int = 30, n_batches: int = 3, batch_size: int = 40, regression: bool = True,
                      seed: int = 0) -> ModuleData:
    """Per key, random rows of `pool` (real network features) as positives and negatives."""
    generator = torch.Generator().manual_seed(seed)
    dim = pool.shape[1]
    classifiers = {}
    for key in (*keys_with_positives, *keys_without_positives):
        rows = pool[torch.randperm(pool.shape[0], generator=generator)]
        count = n_pos if key in keys_with_positives else 0
        positives, rest = rows[:count], rows[count:]
        batches = [rest[i * batch_size:(i + 1) * batch_size] for i in range(n_batches)]
        targets = 0.1 * torch.randn(count, 4, generator=generator)
        classifiers[key] = ClassifierData(positives, batches, positives if regression else None,
                                          targets if regression else None)
    norm_sample = pool[torch.randperm(pool.shape[0], generator=generator)[:400]]
    return ModuleData(name=name, classifiers=classifiers, norm_sample=norm_sample, feature_dim=dim)


@torch.no_grad()
def network_training_set(model: MaskRCNN, taps: FeatureTaps, images: list[torch.Tensor],
                         seed: int = 0) -> TrainingSet:
    """The key layout of `make_training_set`, with samples drawn from the network's own F_r, F_d,
    F_s on `images` (random labels): at test time its features are in distribution."""
    from fastsegm.features.network_pass import NetworkPass, frozen

    network = NetworkPass(model, taps)
    with frozen(model):
        image_list, _ = network.prepare(images, [torch.zeros(0, 4) for _ in images])
        features = network.backbone(image_list)
        rpn = network.rpn(image_list, features, with_proposals=True)
        f_r = torch.cat([level.permute(0, 2, 3, 1).reshape(-1, level.shape[1]) for level in rpn.f_r])
        f_d = network.box_features(features, rpn.proposals, image_list.image_sizes)
        f_s = network.mask_features(features, [p[:6] for p in rpn.proposals], image_list.image_sizes)
    f_s = f_s.permute(0, 2, 3, 1).reshape(-1, f_s.shape[1])
    anchor_types = taps.anchor_types_total
    return TrainingSet(
        rpn=_module_from_pool("rpn", f_r, range(anchor_types - 3), (anchor_types - 3,), n_pos=8,
                              batch_size=20, seed=seed),
        detection=_module_from_pool("detection", f_d, (1, 2), (3,), seed=seed + 1),
        segmentation=_module_from_pool("segmentation", f_s, (1, 2), (), n_pos=200, n_batches=1,
                                       batch_size=300, regression=False, seed=seed + 2),
        meta={"n_B": 3, "BS": 40, "seed": seed, "num_images": len(images), "shuffle": True})


#: Small, fast heads for the tests (M well above the sample counts is capped at n anyway).
SMALL_CONFIG = {
    "rpn": {"M": 40, "maxiter": 10, "sigma": 8.0, "lambda": 1e-4},
    "detection": {"M": 40, "maxiter": 10, "sigma": 8.0, "lambda": 1e-4},
    "segmentation": {"M": 40, "maxiter": 10, "sigma": 8.0, "lambda": 1e-4},
    "seed": 0,
}


def sample_images(seed: int = 0) -> list[torch.Tensor]:
    generator = torch.Generator().manual_seed(seed)
    return [torch.rand(3, 64, 80, generator=generator), torch.rand(3, 72, 60, generator=generator)]
