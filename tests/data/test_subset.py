"""`evenly_spaced`: a deterministic image subset of a split, shaped like the split."""

import pytest

from fastsegm.data.subset import SplitSubset, evenly_spaced


class _Split(list):
    manifest, split_file = "manifest", "val.txt"


def test_evenly_spaced_keeps_every_part_of_the_split_and_its_shape():
    split = _Split(range(40))
    chosen = evenly_spaced(split, 8)
    assert isinstance(chosen, SplitSubset) and [chosen[i] for i in range(len(chosen))] == [0, 5, 10, 15, 20, 25, 30, 35]
    assert (chosen.manifest, chosen.split_file) == ("manifest", "val.txt")
    assert [evenly_spaced(split, 3)[i] for i in range(3)] == [0, 13, 26]
    assert evenly_spaced(split, None) is split and evenly_spaced(split, 40) is split
    with pytest.raises(ValueError, match="at least one image"):
        evenly_spaced(split, 0)
