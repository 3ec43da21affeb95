import pytest
import torch

from fastsegm.kernels.centers import BalancedCenters, UniformCenters, make_generator, resolve_center_selector


def _labels(n_pos: int, n_neg: int) -> torch.Tensor:
    return torch.cat([torch.ones(n_pos), -torch.ones(n_neg)])


def test_uniform_distinct_and_seeded():
    X = torch.zeros(100, 2)
    first = UniformCenters().select(X, None, 30, make_generator(7))
    again = UniformCenters().select(X, None, 30, make_generator(7))
    assert first.numel() == 30 and torch.unique(first).numel() == 30
    assert torch.equal(first, again)
    assert UniformCenters().select(X, None, 500, make_generator(0)).sort().values.tolist() == list(range(100))


@pytest.mark.parametrize("n_pos, n_neg, M, expected_pos, expected_neg", [
    (100, 100, 40, 20, 20),   # M/2 from each side
    (10, 100, 40, 10, 30),    # fewer positives than M/2: all of them, the rest negatives
    (100, 5, 40, 35, 5),      # negatives run out: positives fill up to M
    (3, 4, 40, 3, 4),         # M > n: every point
])
def test_balanced_counts(n_pos, n_neg, M, expected_pos, expected_neg):
    Y = _labels(n_pos, n_neg)
    X = torch.zeros(Y.numel(), 2)
    chosen = BalancedCenters().select(X, Y, M, make_generator(3))
    assert torch.unique(chosen).numel() == chosen.numel()
    assert int((Y[chosen] > 0).sum()) == expected_pos
    assert int((Y[chosen] <= 0).sum()) == expected_neg


def test_balanced_uses_first_column_and_needs_labels():
    Y = torch.stack([_labels(50, 50), -_labels(50, 50)], dim=1)
    chosen = BalancedCenters().select(torch.zeros(100, 2), Y, 20, make_generator(0))
    assert int((chosen < 50).sum()) == 10
    with pytest.raises(ValueError, match="needs the labels"):
        BalancedCenters().select(torch.zeros(4, 2), None, 2, make_generator(0))


def test_resolve():
    assert isinstance(resolve_center_selector("balanced"), BalancedCenters)
    with pytest.raises(ValueError, match="unknown center_selection"):
        resolve_center_selector("kmeans")
    with pytest.raises(ValueError, match="object with"):
        resolve_center_selector(42)
