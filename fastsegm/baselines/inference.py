"""Inference with a fine-tuned Mask R-CNN: torchvision's own test-mode path.

The model's RPN (test-mode proposal selection of its preset), box predictor (softmax scores,
per-class NMS, torchvision's score threshold) and mask logits (sigmoid, pasted into the image as
torchvision pastes masks), then the masks thresholded at 0.5, as the kernel heads' predictor does.
"""

from __future__ import annotations

import contextlib
from typing import Iterator

import torch
from torch import nn

#: Pasted mask probability at and above which a pixel belongs to the object.
MASK_THRESHOLD = 0.5


@contextlib.contextmanager
def evaluation_mode(model: nn.Module) -> Iterator[nn.Module]:
    """Eval mode inside the block; every module's training flag is restored after it."""
    modes = [(module, module.training) for module in model.modules()]
    model.eval()
    try:
        yield model
    finally:
        for module, mode in modes:
            module.training = mode


class FinetunedPredictor:
    """Predicts with a torchvision MaskRCNN; the same `predict` contract as
    `fastsegm.heads.OnlinePredictor`."""

    def __init__(self, model: nn.Module) -> None:
        self.model = model

    def predict(self, images: list[torch.Tensor]) -> list[dict[str, torch.Tensor]]:
        """images: list of (3, H, W) float tensors in [0, 1] on the model's device.

        Returns one dict per image: boxes (N, 4) float32 `[x1, y1, x2, y2]` in original image
        pixels, scores (N,) softmax class scores (descending), labels (N,) int64 class ids,
        masks (N, H, W) uint8 in {0, 1}. Raises ValueError for an image that is not (3, H, W).
        """
        for index, image in enumerate(images):
            if image.ndim != 3 or image.shape[0] != 3:
                raise ValueError(f"image {index}: expected a (3, H, W) tensor, got shape {tuple(image.shape)}")
        if not images:
            return []
        with evaluation_mode(self.model), torch.inference_mode():
            outputs = self.model(list(images))
        results = []
        for image, output in zip(images, outputs):
            masks = output["masks"]
            if masks.shape[0] == 0:
                binary = torch.zeros((0, *image.shape[-2:]), dtype=torch.uint8, device=masks.device)
            else:
                binary = (masks[:, 0] >= MASK_THRESHOLD).to(torch.uint8)
            results.append({"boxes": output["boxes"].to(torch.float32), "scores": output["scores"],
                            "labels": output["labels"].to(torch.int64), "masks": binary})
        return results
