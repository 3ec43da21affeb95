"""The normalisation sample of docs/method.md#normalisation: 4000 training vectors per module, 80 %
positives spread evenly over the keys that have positives, 20 % negatives spread evenly over the
negative batches.
The FeatureNormalizer then only fits mu and m on it.
"""

from __future__ import annotations

from typing import Sequence

import torch

from fastsegm.features.training_set import ClassifierData


def spread_evenly(available: Sequence[int], total: int) -> list[int]:
    """How many to take from each source: as equal as possible, never more than a source has.

    Sources that run short leave their share to the others (water filling). The result sums to
    min(total, sum(available)); uncapped sources differ by at most one.
    """
    order = sorted(range(len(available)), key=lambda i: (available[i], i))
    taken = [0] * len(available)
    remaining = min(int(total), int(sum(available)))
    for position, source in enumerate(order):
        share = -(-remaining // (len(order) - position))
        taken[source] = min(int(available[source]), share)
        remaining -= taken[source]
    return taken


def _draw(pieces: list[torch.Tensor], counts: list[int], generator: torch.Generator) -> list[torch.Tensor]:
    return [piece[torch.randperm(piece.shape[0], generator=generator)[:count]]
            for piece, count in zip(pieces, counts) if count]


def draw_norm_sample(classifiers: dict[int, ClassifierData], feature_dim: int,
                     generator: torch.Generator, total: int = 4000,
                     positive_fraction: float = 0.8) -> torch.Tensor:
    """(<= total, feature_dim) vectors drawn without replacement from the classifiers' data.

    round(total * positive_fraction) positives spread over the keys with positives, the rest
    negatives spread over every classifier's negative batches. Fewer when the data run short.
    """
    keys = sorted(classifiers)
    positives = [classifiers[k].positives for k in keys if classifiers[k].positives.shape[0]]
    batches = [b for k in keys for b in classifiers[k].negative_batches if b.shape[0]]
    wanted_pos = int(round(total * positive_fraction))
    parts = _draw(positives, spread_evenly([p.shape[0] for p in positives], wanted_pos), generator)
    parts += _draw(batches, spread_evenly([b.shape[0] for b in batches], total - wanted_pos), generator)
    if not parts:
        return torch.zeros(0, feature_dim)
    return torch.cat(parts)
