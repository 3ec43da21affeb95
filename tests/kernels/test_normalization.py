import pytest
import torch

from fastsegm.kernels import FeatureNormalizer, NotFittedError


@pytest.fixture
def sample():
    g = torch.Generator().manual_seed(6)
    return torch.randn(300, 8, generator=g) * 3 + 5  # far from the origin: the two conventions differ


def test_default_uses_mean_norm_of_raw_vectors(sample):
    model = FeatureNormalizer().fit(sample)
    x = sample.double()
    assert model.mean_norm_ == pytest.approx(float(x.norm(dim=1).mean()), rel=1e-12)
    torch.testing.assert_close(model.mu_, x.mean(0))
    out = model.transform(sample)
    torch.testing.assert_close(out.double(), (x - x.mean(0)) * 20 / x.norm(dim=1).mean(), rtol=1e-5, atol=1e-5)
    assert out.dtype == torch.float32
    # The authors' convention: the normalised mean norm is NOT 20 (it is smaller, the mean was removed).
    assert float(out.norm(dim=1).mean()) < 19


def test_centred_option_gives_mean_norm_target(sample):
    out = FeatureNormalizer(target_norm=20.0, centred=True).fit_transform(sample)
    assert float(out.double().norm(dim=1).mean()) == pytest.approx(20.0, rel=1e-5)


def test_statistics_come_from_the_fit_sample_only(sample):
    model = FeatureNormalizer().fit(sample[:100])
    other = sample[100:]
    expected = (other.double() - sample[:100].double().mean(0)) * 20 / sample[:100].double().norm(dim=1).mean()
    torch.testing.assert_close(model.transform(other).double(), expected, rtol=1e-5, atol=1e-5)


def test_bad_inputs(sample):
    with pytest.raises(ValueError, match="mean norm is 0"):
        FeatureNormalizer().fit(torch.zeros(4, 3))
    with pytest.raises(ValueError, match="X is empty"):
        FeatureNormalizer().fit(torch.zeros(0, 3))
    with pytest.raises(NotFittedError):
        FeatureNormalizer().transform(sample)
    with pytest.raises(ValueError, match="X has 3 features, the model was fitted on 8"):
        FeatureNormalizer().fit(sample).transform(torch.zeros(2, 3))
    bad = sample.clone()
    bad[0, 0] = float("inf")
    with pytest.raises(ValueError, match="NaN or inf"):
        FeatureNormalizer().fit(bad)
