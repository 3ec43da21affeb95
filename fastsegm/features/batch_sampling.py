"""One batch of training images -> one record of sampled F_r, F_d, F_s per image
(docs/method.md#sampling).

A record is a flat dict of CPU tensors named as in `fastsegm.features.cache` (`*_row` indices
local to the image). Each image draws from its own generators, seeded by (trial seed, image
index, part), so the samples do not depend on batching, resuming, or which parts run: Ours and
O-OS extracted with one seed hold the same detection samples.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import torch

from fastsegm.data.sample import Sample
from fastsegm.features.anchors import anchor_layout, sample_rpn
from fastsegm.features.mask_pixels import gather_pixel_features, mask_targets, sample_mask_pixels
from fastsegm.features.network_pass import NetworkPass
from fastsegm.features.rois import sample_rois
from fastsegm.features.sampling import generator_for

#: Third seed component per part, so the parts' draws are independent of each other.
PART_STREAMS = {"rpn": 1, "detection": 2, "segmentation": 3}
FLOAT16_MAX = 65504.0


@dataclasses.dataclass(frozen=True)
class SamplingSettings:
    """The sampling rules of docs/method.md#sampling (the defaults are the method's) and the storage
    dtype."""

    quota: int
    seed: int
    r: float = 0.3
    rpn_pos_iou: float = 0.7
    rpn_neg_iou: float = 0.3
    rpn_reg_iou: float | None = None
    det_pos_iou: float = 0.6
    det_neg_iou: float = 0.3
    # "iou": the positives are the RoIs above det_pos_iou (the paper); "gt": the GT boxes only
    # (the authors' code), the RoIs above det_pos_iou being the regression samples.
    det_positives: str = "iou"
    float16: bool = True


def _store(features: torch.Tensor, settings: SamplingSettings, what: str, source: str) -> torch.Tensor:
    """Features as stored: CPU, float16 or float32; refuses values float16 cannot hold."""
    if features.numel():
        peak = float(features.abs().max())
        if peak != peak or peak == float("inf"):
            raise ValueError(f"{source}: {what} features are not finite (a broken model file?)")
        if settings.float16 and peak > FLOAT16_MAX:
            raise ValueError(f"{source}: {what} features reach {peak:.3g}, beyond float16; "
                             "extract with float16 off (--float32)")
    return features.to(torch.float16 if settings.float16 else torch.float32).cpu()


def _index(values: torch.Tensor) -> torch.Tensor:
    return values.to(torch.int32).cpu()


def _image_part(index: int, sample: Sample) -> dict[str, torch.Tensor]:
    labels = torch.as_tensor(sample.labels, dtype=torch.int64).reshape(-1)
    if labels.numel() and int(labels.min()) < 1:
        raise ValueError(f"{sample.source}: class ids must be >= 1 (0 is background), got {labels.tolist()}")
    return {"image.index": torch.tensor([index], dtype=torch.int64),
            "image.id": torch.tensor([int(sample.image_id)], dtype=torch.int64),
            "gt.image": torch.full((labels.numel(),), index, dtype=torch.int32),
            "gt.label": labels}


def _add_rpn(records, npass: NetworkPass, rpn_out, image_sizes, gt_boxes, indices, samples,
             settings: SamplingSettings) -> None:
    device = npass.device
    types, locations = anchor_layout(rpn_out.anchors_per_location, rpn_out.grid_sizes, device)
    total_types = sum(rpn_out.anchors_per_location)
    if total_types != npass.taps.anchor_types_total:
        raise ValueError(f"feature taps declare {npass.taps.anchor_types_total} anchor types, the "
                         f"model's anchor generator makes {total_types} "
                         f"({rpn_out.anchors_per_location} per level)")
    for i, (record, index, sample) in enumerate(zip(records, indices, samples)):
        anchors = rpn_out.anchors[i]
        if anchors.shape[0] != types.shape[0]:
            raise ValueError(f"{sample.source}: {anchors.shape[0]} anchors but {types.shape[0]} "
                             "anchor positions on the F_r maps (anchor generator and tap disagree)")
        f_r = torch.cat([level[i].flatten(1) for level in rpn_out.f_r], dim=1).T
        chosen = sample_rpn(anchors, types, locations, image_sizes[i], gt_boxes[i], settings.quota,
                            generator_for(settings.seed, index, PART_STREAMS["rpn"]),
                            settings.rpn_pos_iou, settings.rpn_neg_iou, settings.rpn_reg_iou)
        record["rpn.features"] = _store(f_r[chosen.locations], settings, "F_r", sample.source)
        record["rpn.row_image"] = torch.full((chosen.locations.shape[0],), index, dtype=torch.int32)
        record["rpn.location"] = _index(chosen.locations)
        record["rpn.pos_row"], record["rpn.pos_type"] = _index(chosen.pos_row), _index(chosen.pos_type)
        record["rpn.pos_target"] = chosen.pos_target.cpu()
        record["rpn.neg_row"], record["rpn.neg_type"] = _index(chosen.neg_row), _index(chosen.neg_type)
        if chosen.reg_row is not None:
            record["rpn.reg_row"], record["rpn.reg_type"] = _index(chosen.reg_row), _index(chosen.reg_type)
            record["rpn.reg_target"] = chosen.reg_target.cpu()


def _add_detection(records, npass: NetworkPass, features, proposals, image_sizes, gt_boxes,
                   gt_labels, indices, samples, settings: SamplingSettings) -> None:
    chosen_all, boxes = [], []
    for i, index in enumerate(indices):
        rois = torch.cat([proposals[i], gt_boxes[i]])
        chosen = sample_rois(rois, gt_boxes[i], gt_labels[i], settings.quota,
                             generator_for(settings.seed, index, PART_STREAMS["detection"]),
                             settings.det_pos_iou, settings.det_neg_iou, settings.det_positives)
        chosen_all.append(chosen)
        boxes.append(rois[chosen.rois])
    counts = [b.shape[0] for b in boxes]
    # F_d only for the RoIs that were sampled: RoIs are independent in the frozen head, so this
    # gives the same vectors as running the head on all proposals, at a fraction of the cost.
    f_d = npass.box_features(features, boxes, image_sizes) if sum(counts) else torch.zeros(0, 0)
    for record, chosen, f_image, box, index, sample in zip(records, chosen_all, torch.split(f_d, counts),
                                                            boxes, indices, samples):
        record["detection.features"] = _store(f_image, settings, "F_d", sample.source)
        record["detection.row_image"] = torch.full((f_image.shape[0],), index, dtype=torch.int32)
        record["detection.box"] = box.cpu()
        record["detection.pos_row"] = _index(chosen.pos_row)
        record["detection.pos_class"] = _index(chosen.pos_class)
        record["detection.pos_target"] = chosen.pos_target.cpu()
        record["detection.neg_row"] = _index(chosen.neg_row)
        record["detection.neg_class"] = _index(chosen.neg_class)
        record["detection.buffer_row"] = _index(chosen.buffer_row)
        if chosen.reg_row is not None:
            record["detection.reg_row"] = _index(chosen.reg_row)
            record["detection.reg_class"] = _index(chosen.reg_class)
            record["detection.reg_target"] = chosen.reg_target.cpu()


def _add_segmentation(records, npass: NetworkPass, features, image_sizes, gt_boxes, indices,
                      samples, settings: SamplingSettings) -> None:
    counts = [b.shape[0] for b in gt_boxes]
    if not sum(counts):
        f_s_all = torch.zeros(0, 0, 1, 1)
    else:
        f_s_all = npass.mask_features(features, gt_boxes, image_sizes)
    if f_s_all.shape[-1] != f_s_all.shape[-2]:
        raise ValueError(f"F_s must be square (s x s), the mask tap gives {tuple(f_s_all.shape[-2:])}")
    size = int(f_s_all.shape[-1])
    for record, f_s, index, sample in zip(records, torch.split(f_s_all, counts), indices, samples):
        masks = torch.as_tensor(sample.masks)
        targets = mask_targets(masks, torch.as_tensor(sample.boxes), size)
        pixels = sample_mask_pixels(targets, settings.r,
                                    generator_for(settings.seed, index, PART_STREAMS["segmentation"]))
        labels = torch.as_tensor(sample.labels, dtype=torch.int64).reshape(-1)
        picked = gather_pixel_features(f_s, pixels.to(f_s.device))
        record["segmentation.features"] = _store(picked, settings, "F_s", sample.source)
        record["segmentation.row_image"] = torch.full((picked.shape[0],), index, dtype=torch.int32)
        record["segmentation.class"] = _index(labels[pixels.instance])
        record["segmentation.instance"] = _index(pixels.instance)
        record["segmentation.pixel"] = _index(pixels.pixel)
        record["segmentation.positive"] = pixels.positive.cpu()


def sample_batch(npass: NetworkPass, samples: Sequence[Sample], indices: Sequence[int],
                 modules: Sequence[str], settings: SamplingSettings) -> list[dict[str, torch.Tensor]]:
    """Run the frozen network on a batch and sample every requested part, image by image.

    samples: the dataset's `Sample`s; indices: their 0-based positions in the training list.
    modules: subset of ("rpn", "detection", "segmentation"). Call inside `network_pass.frozen`.
    Returns one record per image.
    """
    images, boxes, labels = [], [], []
    for sample in samples:
        image, target = sample.to_torchvision()
        images.append(image)
        boxes.append(target["boxes"])
        labels.append(target["labels"].to(npass.device))
    records = [_image_part(index, sample) for index, sample in zip(indices, samples)]
    image_list, gt_boxes = npass.prepare(images, boxes)
    features = npass.backbone(image_list)
    sizes = image_list.image_sizes
    if "rpn" in modules or "detection" in modules:
        rpn_out = npass.rpn(image_list, features, with_proposals="detection" in modules)
        if "rpn" in modules:
            _add_rpn(records, npass, rpn_out, sizes, gt_boxes, indices, samples, settings)
        if "detection" in modules:
            _add_detection(records, npass, features, rpn_out.proposals, sizes, gt_boxes, labels,
                           indices, samples, settings)
    if "segmentation" in modules:
        _add_segmentation(records, npass, features, sizes, gt_boxes, indices, samples, settings)
    return records
