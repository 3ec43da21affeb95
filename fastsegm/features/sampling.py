"""Uniform sampling without replacement inside groups, vectorised, with reproducible seeds.

Every quota of docs/method.md#sampling ("sample k negatives of anchor type a in this image", "keep
floor(r * count) pixels of this instance") is the same operation: give each candidate a random
key, order the candidates of each group by key, keep the first `quota` of the group. Taking the
first k' < k of the same order is again a uniform sample, which is what makes the n_B sweep
exact (docs/method.md#sampling, "Without replacement").
"""

from __future__ import annotations

import numpy as np
import torch


def derived_seed(*parts: int) -> int:
    """A 63-bit seed determined by `parts` (e.g. trial seed, image index, purpose).

    Each image gets its own generator from (seed, image index), so an extraction that resumes
    half-way draws exactly what an uninterrupted one would.
    """
    state = np.random.SeedSequence([int(p) & 0xFFFFFFFFFFFFFFFF for p in parts]).generate_state(2)
    return int((int(state[0]) << 32 | int(state[1])) & 0x7FFFFFFFFFFFFFFF)


def generator_for(*parts: int) -> torch.Generator:
    """A CPU `torch.Generator` seeded with `derived_seed(*parts)`."""
    return torch.Generator().manual_seed(derived_seed(*parts))


def random_keys(n: int, generator: torch.Generator, device: torch.device | str = "cpu") -> torch.Tensor:
    """(n,) float64 uniform keys drawn on the CPU (so results do not depend on the device)."""
    return torch.rand(n, generator=generator, dtype=torch.float64).to(device)


def rank_within_groups(groups: torch.Tensor, keys: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Order elements by (group, key) and give each its 0-based rank inside its group.

    groups: (n,) int64 non-negative group ids (< 2**40); keys: (n,) float in [0, 1).
    Returns (order, rank): `order` (n,) permutation of 0..n-1 sorted by group then key, and
    `rank` (n,) where rank[i] is the rank of element order[i] inside its group.
    """
    n = groups.shape[0]
    if n == 0:
        empty = torch.zeros(0, dtype=torch.int64, device=groups.device)
        return empty, empty
    # One sort on group + key (float64 keeps the key's order inside a group) instead of two.
    order = torch.argsort(groups.to(torch.float64) + keys.to(torch.float64))
    sorted_groups = groups[order]
    positions = torch.arange(n, device=groups.device)
    is_start = torch.ones(n, dtype=torch.bool, device=groups.device)
    is_start[1:] = sorted_groups[1:] != sorted_groups[:-1]
    group_start = torch.where(is_start, positions, torch.zeros_like(positions)).cummax(0).values
    return order, positions - group_start


def sample_per_group(groups: torch.Tensor, quota: int | torch.Tensor, generator: torch.Generator,
                     keys: torch.Tensor | None = None) -> torch.Tensor:
    """Uniform sample without replacement of `quota` elements of every group (all when fewer).

    groups: (n,) int64 non-negative group ids. quota: one int for every group, or an (G,) int64
    tensor indexed by group id. keys: optional (n,) random keys (drawn from `generator` if None).
    Returns the selected element indices (m,) int64, ordered by group and, inside a group, in
    random order (so the first k' of a group are a uniform sample of size k').
    """
    if keys is None:
        keys = random_keys(groups.shape[0], generator, groups.device)
    order, rank = rank_within_groups(groups, keys)
    if isinstance(quota, torch.Tensor):
        limit = quota.to(groups.device)[groups[order]]
    else:
        limit = int(quota)
    return order[rank < limit]


def floor_fraction(counts: torch.Tensor, fraction: float) -> torch.Tensor:
    """floor(fraction * counts) as int64, robust to binary rounding (0.3 * 10 gives 3, not 2)."""
    return torch.floor(counts.to(torch.float64) * float(fraction) + 1e-9).to(torch.int64)
