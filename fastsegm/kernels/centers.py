"""Choice of the Nystrom centres: uniform, or balanced between positives and negatives
(docs/method.md#falkon).

A selector is any object with `select(X, Y, M, generator) -> LongTensor` of distinct row indices
(and a `name` if the estimator is to be saved); Falkon calls it once per fit.
"""

from __future__ import annotations

import torch


def _pick(candidates: torch.Tensor, count: int, generator: torch.Generator) -> torch.Tensor:
    """`count` distinct entries of `candidates` (1-D, CPU), uniformly without replacement."""
    order = torch.randperm(candidates.numel(), generator=generator)[:count]
    return candidates[order]


class UniformCenters:
    """min(M, n) rows drawn uniformly without replacement."""

    name = "uniform"

    def select(self, X: torch.Tensor, Y: torch.Tensor | None, M: int, generator: torch.Generator) -> torch.Tensor:
        """Indices (min(M, n),) into the rows of X, on the CPU."""
        n = X.shape[0]
        return torch.randperm(n, generator=generator)[: min(int(M), n)]


class BalancedCenters:
    """The paper's choice: up to M/2 centres from the positives, the rest from the negatives.

    Positives are the rows with Y > 0 (first column when Y has several). All draws are without
    replacement. When one side is too small, the other side fills the remainder, so that
    min(M, n) centres are always returned (M_eff = min(M, n), docs/method.md#falkon).
    """

    name = "balanced"

    def select(self, X: torch.Tensor, Y: torch.Tensor | None, M: int, generator: torch.Generator) -> torch.Tensor:
        """Indices (min(M, n),) into the rows of X, on the CPU.

        Raises ValueError when Y is missing (the balance needs labels).
        """
        if Y is None:
            raise ValueError("balanced centre selection needs the labels Y")
        n = X.shape[0]
        m_eff = min(int(M), n)
        labels = Y.reshape(n, -1)[:, 0].detach().to("cpu")
        positives = torch.nonzero(labels > 0).flatten()
        negatives = torch.nonzero(labels <= 0).flatten()
        n_pos = min(positives.numel(), m_eff // 2)
        n_neg = min(negatives.numel(), m_eff - n_pos)
        n_pos = m_eff - n_neg  # positives fill up when negatives are scarce (n_pos <= #positives here)
        chosen = torch.cat([_pick(positives, n_pos, generator), _pick(negatives, n_neg, generator)])
        return chosen


_SELECTORS = {UniformCenters.name: UniformCenters, BalancedCenters.name: BalancedCenters}


def resolve_center_selector(center_selection: object):
    """A selector object from a name ("uniform", "balanced") or an object with `select`.

    Raises ValueError for an unknown name or an object without `select`.
    """
    if isinstance(center_selection, str):
        if center_selection not in _SELECTORS:
            raise ValueError(f"unknown center_selection {center_selection!r}; known: {sorted(_SELECTORS)}")
        return _SELECTORS[center_selection]()
    if not callable(getattr(center_selection, "select", None)):
        raise ValueError(
            f"center_selection must be one of {sorted(_SELECTORS)} or an object with "
            f"select(X, Y, M, generator), got {center_selection!r}")
    return center_selection


def make_generator(seed: int | None) -> torch.Generator:
    """A CPU generator seeded with `seed` (a fresh random seed when None)."""
    generator = torch.Generator()
    if seed is None:
        generator.seed()
    else:
        generator.manual_seed(int(seed))
    return generator
