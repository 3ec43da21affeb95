"""Uniform sampling without replacement inside groups (the quotas of docs/method.md#sampling)."""

import torch

from fastsegm.features.sampling import (derived_seed, floor_fraction, generator_for, rank_within_groups,
                                        sample_per_group)


def test_quota_per_group_without_replacement_and_all_when_fewer():
    groups = torch.tensor([0] * 10 + [1] * 3 + [2] * 7 + [5] * 1)
    chosen = sample_per_group(groups, 4, generator_for(0))
    assert chosen.unique().numel() == chosen.numel()  # no element twice
    counts = torch.bincount(groups[chosen], minlength=6)
    assert counts.tolist() == [4, 3, 4, 0, 0, 1]
    # Ordered by group, so the first k' of a group are a prefix of its draw.
    assert torch.all(groups[chosen][1:] >= groups[chosen][:-1])


def test_per_group_quota_tensor():
    groups = torch.tensor([0, 0, 0, 1, 1, 1, 1])
    chosen = sample_per_group(groups, torch.tensor([1, 3]), generator_for(1))
    assert torch.bincount(groups[chosen]).tolist() == [1, 3]


def test_rank_within_groups():
    groups = torch.tensor([2, 0, 2, 0, 2])
    keys = torch.tensor([0.3, 0.9, 0.1, 0.2, 0.5])
    order, rank = rank_within_groups(groups, keys)
    assert order.tolist() == [3, 1, 2, 0, 4]
    assert rank.tolist() == [0, 1, 0, 1, 2]


def test_selection_is_uniform():
    groups = torch.zeros(10, dtype=torch.int64)
    hits = torch.zeros(10)
    generator = generator_for(3)
    for _ in range(2000):
        hits[sample_per_group(groups, 3, generator)] += 1
    # Each element is chosen with probability 3/10: 600 expected, binomial sd ~ 20.
    assert torch.all((hits - 600).abs() < 100), hits


def test_floor_fraction_is_exact_on_decimal_products():
    counts = torch.tensor([0, 3, 9, 10, 20, 30, 196, 97])
    assert floor_fraction(counts, 0.3).tolist() == [0, 0, 2, 3, 6, 9, 58, 29]


def test_derived_seeds_are_stable_and_distinct():
    assert derived_seed(1, 2, 3) == derived_seed(1, 2, 3)
    assert len({derived_seed(s, i) for s in range(3) for i in range(50)}) == 150
