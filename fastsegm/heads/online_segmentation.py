"""On-line Segmentation: a per-pixel kernel score of the detected class in place of the mask logits.

Every pixel of a detection's F_s map (its C_s-vector) is normalised and scored by the head of the
detection's class; a class without a head scores -2 (sigmoid 0.12, an empty mask after the 0.5
threshold). The sigmoid of the scores is what torchvision's `paste_masks_in_image` pastes.
"""

from __future__ import annotations

import torch

from fastsegm.heads.modules import NO_MODEL_SCORE, OnlineModule

MASK_THRESHOLD = 0.5


def mask_scores(segmentation: OnlineModule | None, mask_features: torch.Tensor,
                labels: torch.Tensor) -> torch.Tensor:
    """Raw per-pixel scores of each detection's class.

    segmentation: the fitted module, or None (every class then scores -2);
    mask_features: (N, C_s, s, s) F_s of N detections; labels: (N,) their class ids.
    Returns (N, 1, s, s) float32 raw scores (same layout as torchvision's per-class mask logits).
    """
    if mask_features.ndim != 4:
        raise ValueError(f"F_s must be (N, C_s, s, s), got shape {tuple(mask_features.shape)}")
    if labels.shape[0] != mask_features.shape[0]:
        raise ValueError(f"{labels.shape[0]} labels for {mask_features.shape[0]} mask feature maps")
    num, channels, height, width = mask_features.shape
    scores = torch.full((num, height * width), NO_MODEL_SCORE, dtype=torch.float32,
                        device=mask_features.device)
    if segmentation is not None and num > 0:
        pixels = mask_features.permute(0, 2, 3, 1).reshape(num, height * width, channels)
        segmentation.check_features(pixels[0], "On-line Segmentation")
        # One prediction per class over all of that class's detections, not one per detection.
        for class_id in torch.unique(labels).tolist():
            if int(class_id) not in segmentation.classifiers:
                continue
            rows = torch.where(labels == class_id)[0]
            class_pixels = pixels[rows].reshape(-1, channels)
            normalized = segmentation.normalize(class_pixels)
            predicted = segmentation.classifier_scores(normalized, [int(class_id)])
            scores[rows] = predicted.reshape(rows.shape[0], height * width).to(scores.device)
    return scores.reshape(num, 1, height, width)


def mask_probabilities(segmentation: OnlineModule | None, mask_features: torch.Tensor,
                       labels: torch.Tensor) -> torch.Tensor:
    """sigmoid(mask_scores(...)): (N, 1, s, s) float32 in (0, 1), ready for mask pasting."""
    return torch.sigmoid(mask_scores(segmentation, mask_features, labels))
