"""What the on-line modules are trained on: the contract between the feature cache and the heads.

The cache (one extraction at the largest n_B) is turned into a `TrainingSet` for a given n_B,
BS and seed: Stage 2 of Alg. 1 (shuffle each classifier's pooled negatives, keep n_B x BS, cut
into n_B batches) has already happened, and the normalisation sample of
docs/method.md#normalisation is drawn.
The heads only consume these tensors; they never see images or the cache layout.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import torch


@dataclasses.dataclass
class ClassifierData:
    """The samples of one classifier (an RPN anchor type, or a detection / segmentation class).

    positives: (p, d) features of the positives (all of them, uncapped).
    negative_batches: the n_B Minibootstrap batches, each (BS, d); fewer, the last one shorter,
        when the classifier's pool holds fewer than n_B x BS negatives ([] when it has none); for
        segmentation one batch holding all sampled negative pixels (no Minibootstrap,
        docs/method.md#minibootstrap).
    reg_features / reg_targets: (q, d) and (q, 4) for the RLS box regressors (the deltas
        of docs/method.md#box-refinement to the arg-max GT); None for segmentation.
    """

    positives: torch.Tensor
    negative_batches: list[torch.Tensor]
    reg_features: torch.Tensor | None = None
    reg_targets: torch.Tensor | None = None

    @property
    def num_negatives(self) -> int:
        return sum(int(b.shape[0]) for b in self.negative_batches)


@dataclasses.dataclass
class ModuleData:
    """The training data of one on-line module.

    name: "rpn", "detection" or "segmentation".
    classifiers: key -> data; the key is the anchor-type index 0..A_total-1 (RPN; with FPN the
        index is level * A + ratio) or the class id 1..C (detection, segmentation). A key absent
        from the dict has no samples at all (it gets no model and scores -2).
    norm_sample: (<= 4000, d) sample for the module's FeatureNormalizer (80 % positives spread
        evenly over the keys that have positives, 20 % negatives spread over the batches).
    feature_dim: d.
    """

    name: str
    classifiers: dict[int, ClassifierData]
    norm_sample: torch.Tensor
    feature_dim: int


@dataclasses.dataclass
class TrainingSet:
    """All three modules' data for one (trial, n_B); a module is None when its pass did not run
    (O-OS has no RPN; Ours Serial's first pass has only the RPN).

    meta: n_B, BS, seed, num_images, shuffle (Stage-2 shuffle on/off), and the cache's config.
    """

    rpn: ModuleData | None
    detection: ModuleData | None
    segmentation: ModuleData | None
    meta: dict[str, Any]
