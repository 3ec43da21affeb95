"""The Minibootstrap (Alg. 1 Stage 3, docs/method.md#minibootstrap): hard-negative mining over
negative batches.

1. cache = N_1; fit on P u cache; 2. drop cached negatives scoring < easy_threshold (-0.9);
3. for j = 2..n_B: add the negatives of N_j scoring > hard_threshold (-0.7), refit on P u cache,
prune easy ones again (skipped after the last fit, whose cache is never used again).
Labels are +1 for positives and -1 for negatives; any estimator with fit / predict works.
"""

from __future__ import annotations

import logging
import time
from typing import Any, Callable, Sequence

import torch

logger = logging.getLogger(__name__)

#: Score of a classifier that has no model (no positives, or an anchor type without samples).
NO_MODEL_SCORE = -2.0


def _check_batches(positives: torch.Tensor, negative_batches: Sequence[torch.Tensor]) -> None:
    if not isinstance(positives, torch.Tensor) or positives.ndim != 2:
        raise ValueError(f"minibootstrap: positives must be a (p, d) tensor, got "
                         f"{getattr(positives, 'shape', type(positives).__name__)}")
    d = positives.shape[1]
    for j, batch in enumerate(negative_batches):
        if not isinstance(batch, torch.Tensor) or batch.ndim != 2 or batch.shape[1] != d:
            raise ValueError(f"minibootstrap: negative batch {j} must be a (b, {d}) tensor, got "
                             f"{getattr(batch, 'shape', type(batch).__name__)}")


def _scores(model: Any, X: torch.Tensor) -> torch.Tensor:
    """First-column scores of `model` on X, as a 1-D tensor on X's device."""
    if X.shape[0] == 0:
        return torch.empty(0, device=X.device)
    scores = model.predict(X)
    return scores.reshape(X.shape[0], -1)[:, 0].to(X.device)


def minibootstrap(make_classifier: Callable[[], Any], positives: torch.Tensor,
                  negative_batches: Sequence[torch.Tensor], easy_threshold: float = -0.9,
                  hard_threshold: float = -0.7) -> tuple[Any | None, list[dict[str, Any]]]:
    """Train one classifier with the Minibootstrap.

    Takes: `make_classifier()` returning a fresh unfitted estimator (fit(X, Y), predict(X));
    positives (p, d); negative_batches [N_1, ..., N_nB], each (b_j, d) (empty batches allowed).
    Returns: (the model of the last fit, or None when p = 0 (its score is NO_MODEL_SCORE), and one
    stats dict per iteration: iteration (1-based), cache_size (negatives in that fit), hard_added,
    easy_removed, seconds). Raises ValueError for tensors of the wrong shape.
    """
    _check_batches(positives, negative_batches)
    stats: list[dict[str, Any]] = []
    if positives.shape[0] == 0:
        return None, stats
    device, d = positives.device, positives.shape[1]
    cache = positives.new_zeros((0, d))
    model = None
    batches = list(negative_batches) or [positives.new_zeros((0, d))]
    for j, batch in enumerate(batches, start=1):
        tic = time.perf_counter()
        batch = batch.to(device=device, dtype=positives.dtype)
        hard = batch if j == 1 else batch[_scores(model, batch) > hard_threshold]
        cache = torch.cat([cache, hard])
        labels = torch.cat([positives.new_ones(positives.shape[0]), -positives.new_ones(cache.shape[0])])
        model = make_classifier().fit(torch.cat([positives, cache]), labels)
        cache_size = cache.shape[0]
        removed = 0
        if j < len(batches):
            keep = _scores(model, cache) >= easy_threshold
            removed = int(cache.shape[0] - int(keep.sum()))
            cache = cache[keep]
        stats.append({"iteration": j, "cache_size": cache_size, "hard_added": int(hard.shape[0]),
                      "easy_removed": removed, "seconds": time.perf_counter() - tic})
        logger.debug("minibootstrap iteration %d: %s", j, stats[-1])
    return model, stats


def fit_once(make_classifier: Callable[[], Any], positives: torch.Tensor, negative_batches: Sequence[torch.Tensor],
             easy_threshold: float = -0.9, hard_threshold: float = -0.7) -> tuple[Any | None, list[dict[str, Any]]]:
    """One fit on the positives and every negative batch: the Minibootstrap's place for a head that
    mines no hard negatives (a training-free memory keeps a sample of them all). Same arguments
    (the thresholds unused) and returns as `minibootstrap`, with one stats dict."""
    _check_batches(positives, negative_batches)
    if positives.shape[0] == 0:
        return None, []
    tic = time.perf_counter()
    negatives = torch.cat([b.to(device=positives.device, dtype=positives.dtype) for b in negative_batches]) \
        if negative_batches else positives.new_zeros((0, positives.shape[1]))
    labels = torch.cat([positives.new_ones(positives.shape[0]), -positives.new_ones(negatives.shape[0])])
    model = make_classifier().fit(torch.cat([positives, negatives]), labels)
    return model, [{"iteration": 1, "cache_size": int(negatives.shape[0]), "hard_added": int(negatives.shape[0]),
                    "easy_removed": 0, "seconds": time.perf_counter() - tic}]
