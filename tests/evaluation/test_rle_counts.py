"""The vectorised decoder of compressed RLE strings against pycocotools' own encoder."""

from __future__ import annotations

import numpy as np
import pytest
from pycocotools import mask as mask_utils

from fastsegm.evaluation.rle_counts import MalformedRLE, decode_counts, foreground_areas


def runs_of(mask: np.ndarray) -> list[int]:
    """Reference: run lengths of a mask in column-major order, starting with background."""
    flat = mask.flatten(order="F").astype(np.int8)
    bounds = np.concatenate(([0], np.flatnonzero(np.diff(flat)) + 1, [flat.size]))
    runs = np.diff(bounds).tolist()
    return [0] + runs if flat[0] == 1 else runs


def encoded(mask: np.ndarray) -> bytes:
    return mask_utils.encode(np.asfortranarray(mask.astype(np.uint8)))["counts"]


def test_decodes_what_pycocotools_encodes():
    rng = np.random.default_rng(0)
    masks = [np.zeros((5, 7)), np.ones((5, 7)), np.zeros((300, 400))]
    masks[2][50:250, 100:390] = 1  # long runs: numbers of several characters, negative deltas
    for _ in range(60):
        height, width = rng.integers(1, 40, size=2)
        masks.append(rng.random((height, width)) < rng.random())
    for mask in masks:
        assert decode_counts(encoded(mask)).tolist() == runs_of(mask)
    strings = [encoded(m) for m in masks]
    areas = foreground_areas(strings, [m.size for m in masks])
    assert areas.tolist() == [int(m.sum()) for m in masks]


def test_many_strings_across_chunks(monkeypatch):
    import fastsegm.evaluation.rle_counts as rle_counts

    monkeypatch.setattr(rle_counts, "CHUNK_CHARS", 16)
    rng = np.random.default_rng(1)
    masks = [rng.random((9, 11)) < 0.5 for _ in range(30)]
    strings = [encoded(m) for m in masks]
    assert foreground_areas(strings, [99] * 30).tolist() == [int(m.sum()) for m in masks]
    with pytest.raises(MalformedRLE) as failure:
        foreground_areas(strings, [99] * 17 + [98] + [99] * 12)
    assert failure.value.index == 17


@pytest.mark.parametrize("damage, reason", [
    (lambda s: s[:-1], "runs cover"),                 # one run short
    (lambda s: s + b"1", "runs cover"),               # one run too many
    (lambda s: s[:2] + b"\x7f" + s[3:], "alphabet"),  # not a counts character
    (lambda s: s + b"a", "middle of a number"),       # continuation bit on the last character
    (lambda s: s + b"a" * 9 + b"1", "longer than"),
])
def test_damaged_strings_are_found(damage, reason):
    good = encoded(np.eye(6)[:, ::-1])
    with pytest.raises(MalformedRLE) as failure:
        foreground_areas([good, damage(good), good], [36, 36, 36])
    assert failure.value.index == 1 and reason in failure.value.reason


def test_negative_run_is_malformed():
    # Runs 3, 2, 3, then "K" = -5 stored as a difference to run 1 (2): a run of -3.
    assert decode_counts(b"323").tolist() == [3, 2, 3]
    with pytest.raises(MalformedRLE, match="negative run"):
        decode_counts(b"323K")
