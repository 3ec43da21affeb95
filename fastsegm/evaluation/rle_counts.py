"""Checking compressed COCO RLE strings before pycocotools reads them.

pycocotools trusts its input: a counts string whose runs do not add up to height * width makes its C
code read or write past the end of a buffer (a crash or a silently wrong IoU). These functions
decode the run lengths of many strings at once with numpy (the encoding of pycocotools'
`rleToString`: 5 bits per character offset by 48, bit 0x20 = "more characters follow", bit 0x10 of
the last character = negative, and from the fourth run on each value is stored as the difference
to the run two places before), so that a whole YCB-Video-sized prediction file is checked in about
a second, with no mask decoded.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

#: A run length of a mask with fewer than 2**32 pixels, or its difference to another one, takes at
#: most 7 characters (35 bits); a longer number can only come from a damaged string.
MAX_CHARS_PER_NUMBER = 7
#: Strings are decoded in chunks of about this many characters, to bound the temporary arrays.
CHUNK_CHARS = 1 << 22


class MalformedRLE(ValueError):
    """A counts string that pycocotools must not read: `index` (in the list checked) and `reason`."""

    def __init__(self, index: int, reason: str):
        super().__init__(f"RLE {index}: {reason}")
        self.index, self.reason = index, reason


def decode_counts(counts: bytes | str) -> np.ndarray:
    """The run lengths (int64, first run = background) stored in one compressed RLE string.

    Raises MalformedRLE (a ValueError) if the string is not a well-formed pycocotools counts string
    (a character outside the alphabet, a number cut off, a negative run).
    """
    data = counts.encode("ascii", errors="replace") if isinstance(counts, str) else counts
    runs, bounds, problem = _decode_chunk([data])
    if problem is not None:
        raise MalformedRLE(*problem)
    return runs[bounds[0]:bounds[1]]


def foreground_areas(strings: Sequence[bytes], totals: Sequence[int] | np.ndarray) -> np.ndarray:
    """Check counts strings and return the number of mask pixels of each, (N,) int64.

    strings: compressed RLE counts (bytes). totals: height * width of each string's mask.
    Raises MalformedRLE naming the first string that is malformed or whose runs do not sum to its
    total. (pycocotools' own `area` cannot be used on more than 255 masks at once with numpy 2: it
    builds its output from `np.array((n,), dtype=np.uint8)`.)
    """
    totals = np.asarray(totals, dtype=np.int64)
    if len(totals) != len(strings):
        raise ValueError(f"{len(strings)} strings but {len(totals)} totals")
    areas = np.zeros(len(strings), np.int64)
    start = 0
    while start < len(strings):
        stop, size = start, 0
        while stop < len(strings) and (size < CHUNK_CHARS or stop == start):
            size += len(strings[stop])
            stop += 1
        runs, bounds, problem = _decode_chunk(strings[start:stop])
        if problem is not None:
            raise MalformedRLE(start + problem[0], problem[1])
        sums = _segment_sums(runs, bounds)
        wrong = np.flatnonzero(sums != totals[start:stop])
        if wrong.size:
            i = int(wrong[0])
            raise MalformedRLE(start + i, f"its runs cover {int(sums[i])} pixels, but the mask has "
                                          f"height * width = {int(totals[start + i])}")
        index_in_string = np.arange(runs.size) - np.repeat(bounds[:-1], np.diff(bounds))
        areas[start:stop] = _segment_sums(np.where(index_in_string % 2 == 1, runs, 0), bounds)
        start = stop
    return areas


def _segment_sums(values: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """Sum of values[bounds[i]:bounds[i + 1]] for each i (0 for an empty segment)."""
    csum = np.concatenate(([0], np.cumsum(values)))
    return csum[bounds[1:]] - csum[bounds[:-1]]


def _decode_chunk(strings: Sequence[bytes]) -> tuple[np.ndarray, np.ndarray, tuple[int, str] | None]:
    """Decode several counts strings at once.

    Returns (runs, bounds, problem): the run lengths of all strings concatenated, the offsets of
    each string's runs in them (len(strings) + 1 values), and None or (index, reason) of the first
    malformed string (then runs and bounds are not meaningful).
    """
    n = len(strings)
    lengths = np.fromiter((len(s) for s in strings), dtype=np.int64, count=n)
    if lengths.sum() == 0:
        return np.zeros(0, np.int64), np.zeros(n + 1, np.int64), None
    chars = np.frombuffer(b"".join(strings), dtype=np.uint8).astype(np.int64) - 48
    string_of_char = np.repeat(np.arange(n), lengths)

    bad = np.flatnonzero((chars < 0) | (chars > 63))
    if bad.size:
        return _failed(int(string_of_char[bad[0]]), "it holds a character outside the RLE alphabet "
                                                      "(ASCII 48-111)")
    is_last = (chars & 0x20) == 0
    string_ends = np.cumsum(lengths)[lengths > 0] - 1
    cut = string_ends[~is_last[string_ends]]
    if cut.size:
        return _failed(int(string_of_char[cut[0]]), "it ends in the middle of a number")

    ends = np.flatnonzero(is_last)
    starts = np.concatenate(([0], ends[:-1] + 1))
    n_chars = ends - starts + 1
    too_long = np.flatnonzero(n_chars > MAX_CHARS_PER_NUMBER)
    if too_long.size:
        return _failed(int(string_of_char[ends[too_long[0]]]),
                       f"it holds a number longer than {MAX_CHARS_PER_NUMBER} characters")
    number_of_char = np.cumsum(is_last) - is_last
    position = np.arange(chars.size) - starts[number_of_char]
    values = np.add.reduceat((chars & 0x1F) << (5 * position), starts)
    negative = (chars[ends] & 0x10) != 0
    values[negative] -= np.left_shift(1, 5 * n_chars[negative])

    # Undo the difference coding: run j (j >= 3) = stored value + run j - 2, i.e. a running sum
    # along the odd runs (from run 1) and along the even runs (from run 2) of each string.
    string_of_number = string_of_char[ends]
    numbers_per_string = np.bincount(string_of_number, minlength=n)
    bounds = np.concatenate(([0], np.cumsum(numbers_per_string)))
    index_in_string = np.arange(values.size) - bounds[string_of_number]
    runs = values.copy()
    for first in (1, 2):
        chain = (index_in_string >= first) & (index_in_string % 2 == first % 2)
        chain_values = values[chain]
        running = np.cumsum(chain_values)
        chain_start = index_in_string[chain] == first
        base = (running - chain_values)[chain_start]
        runs[chain] = running - base[np.cumsum(chain_start) - 1]
    negative_run = np.flatnonzero(runs < 0)
    if negative_run.size:
        return _failed(int(string_of_number[negative_run[0]]), "it decodes to a negative run length")
    return runs, bounds, None


def _failed(index: int, reason: str) -> tuple[np.ndarray, np.ndarray, tuple[int, str]]:
    return np.zeros(0, np.int64), np.zeros(0, np.int64), (index, reason)
