import pytest
import torch

from fastsegm.kernels import NO_MODEL_SCORE, Falkon, GaussianKernel, minibootstrap

ID = 3  # feature column holding a row id; model j scores a row by its feature j


class ColumnScorer:
    """A fake classifier with known scores: the j-th one created scores rows by feature column j."""

    def __init__(self, index):
        self.index = index

    def fit(self, X, Y):
        self.X, self.Y = X.clone(), Y.clone()
        return self

    def predict(self, X):
        return X[:, self.index]


def _rows(ids, scores_by_model):
    """Rows [score model 0, score model 1, score model 2, id]."""
    columns = [torch.tensor(s, dtype=torch.float64) for s in scores_by_model]
    return torch.stack(columns + [torch.tensor(ids, dtype=torch.float64)], dim=1)


def test_easy_and_hard_rules_exactly():
    positives = _rows([100, 101], [[1, 1], [1, 1], [1, 1]])
    batch1 = _rows([1, 2, 3, 4], [[-0.95, -0.9, -0.91, 0.2], [-1, -0.95, -1, 0.0], [-1] * 4])
    batch2 = _rows([5, 6, 7, 8], [[-0.7, -0.69, 0.5, -0.8], [0, -0.901, -0.9, 0], [-1] * 4])
    batch3 = _rows([9, 10, 11], [[0] * 3, [-0.71, 0.9, -0.6], [-1] * 3])
    created = []

    def make():
        created.append(ColumnScorer(len(created)))
        return created[-1]

    model, stats = minibootstrap(make, positives, [batch1, batch2, batch3])
    assert model is created[-1] and len(created) == 3
    # Fit 1: every negative of N_1. Prune: -0.95 and -0.91 are easy (< -0.9), -0.9 itself is kept.
    # Fit 2: N_2 rows scoring > -0.7 (not -0.7 itself) join [2, 4]. Prune with model 2: ids 2, 6.
    # Fit 3: [4, 7] + hard of N_3 [10, 11]; no pruning after the last fit.
    expected_negatives = [[1, 2, 3, 4], [2, 4, 6, 7], [4, 7, 10, 11]]
    for scorer, negatives in zip(created, expected_negatives):
        assert scorer.X[:, ID].tolist() == [100, 101] + negatives
        assert scorer.Y.tolist() == [1, 1] + [-1] * len(negatives)
    assert [{k: s[k] for k in ("iteration", "cache_size", "hard_added", "easy_removed")} for s in stats] == [
        {"iteration": 1, "cache_size": 4, "hard_added": 4, "easy_removed": 2},
        {"iteration": 2, "cache_size": 4, "hard_added": 2, "easy_removed": 2},
        {"iteration": 3, "cache_size": 4, "hard_added": 2, "easy_removed": 0},
    ]
    assert all(s["seconds"] >= 0 for s in stats)


def test_no_positives_gives_no_model():
    model, stats = minibootstrap(lambda: pytest.fail("must not fit"), torch.zeros(0, 3), [torch.zeros(5, 3)])
    assert model is None and stats == []
    assert NO_MODEL_SCORE == -2.0


def test_empty_batches_and_no_batches():
    created = []

    def make():
        created.append(ColumnScorer(0))
        return created[-1]

    positives = torch.ones(2, 4)
    model, stats = minibootstrap(make, positives, [])
    assert model.Y.tolist() == [1, 1] and stats[0]["cache_size"] == 0
    model, stats = minibootstrap(make, positives, [torch.zeros(0, 4), torch.zeros(0, 4)])
    assert [s["cache_size"] for s in stats] == [0, 0]


def test_bad_shapes():
    with pytest.raises(ValueError, match=r"negative batch 1 must be a \(b, 3\) tensor"):
        minibootstrap(lambda: None, torch.ones(2, 3), [torch.zeros(2, 3), torch.zeros(2, 4)])
    with pytest.raises(ValueError, match=r"positives must be a \(p, d\) tensor"):
        minibootstrap(lambda: None, torch.ones(3), [])


def test_with_falkon():
    g = torch.Generator().manual_seed(8)
    positives = torch.randn(40, 5, generator=g, dtype=torch.float64) * 0.3 + 1.0
    batches = [torch.randn(200, 5, generator=g, dtype=torch.float64) for _ in range(3)]
    model, stats = minibootstrap(lambda: Falkon(GaussianKernel(1.0), 1e-3, M=50, seed=0), positives, batches)
    assert isinstance(model, Falkon) and len(stats) == 3
    assert stats[1]["hard_added"] < 200  # most negatives of later batches are easy
    assert float(model.predict(positives).mean()) > 0 > float(model.predict(batches[0]).mean())
