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
        areas[start:stop] = _odd_run_sums(runs, bounds)
        start = stop
    return areas


def _segment_sums(values: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """Sum of values[bounds[i]:bounds[i + 1]] for each i (0 for an empty segment)."""
    csum = np.concatenate(([0], np.cumsum(values)))
    return csum[bounds[1:]] - csum[bounds[:-1]]


def _odd_run_sums(runs: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """Sum of the odd-numbered runs (the foreground) of each string: runs[bounds[i] + 1::2] up to
    bounds[i + 1], taken from the running sum of the array's elements of that parity."""
    lo, hi = bounds[:-1] + 1, bounds[1:]
    sums = np.zeros(lo.size, np.int64)
    for parity in (0, 1):
        csum = np.concatenate(([0], np.cumsum(runs[parity::2])))
        mine = (lo % 2) == parity
        # elements of this parity in [a, b) are part indices ceil((a - parity) / 2) up to ...
        first, stop = (lo[mine] - parity + 1) // 2, np.maximum((hi[mine] - parity + 1) // 2, 0)
        sums[mine] = csum[np.maximum(stop, first)] - csum[first]
    return sums


def _decode_chunk(strings: Sequence[bytes]) -> tuple[np.ndarray, np.ndarray, tuple[int, str] | None]:
    """Decode several counts strings at once.

    Returns (runs, bounds, problem): the run lengths of all strings concatenated, the offsets of
    each string's runs in them (len(strings) + 1 values), and None or (index, reason) of the first
    malformed string (then runs and bounds are not meaningful). Works on the characters only where
    it must and otherwise on the numbers (about 2.5 characters each).
    """
    n = len(strings)
    lengths = np.fromiter((len(s) for s in strings), dtype=np.int64, count=n)
    char_bounds = np.concatenate(([0], np.cumsum(lengths)))
    if char_bounds[-1] == 0:
        return np.zeros(0, np.int64), np.zeros(n + 1, np.int64), None

    def string_of(char_index: int) -> int:
        return int(np.searchsorted(char_bounds, char_index, side="right") - 1)

    codes = np.frombuffer(b"".join(strings), dtype=np.uint8) - np.uint8(48)  # wraps below "0"
    bad = np.flatnonzero(codes > 63)
    if bad.size:
        return _failed(string_of(bad[0]), "it holds a character outside the RLE alphabet "
                                          "(ASCII 48-111)")
    is_last = (codes & 0x20) == 0
    cut = np.flatnonzero(~is_last[char_bounds[1:][lengths > 0] - 1])
    if cut.size:
        return _failed(int(np.flatnonzero(lengths > 0)[cut[0]]), "it ends in the middle of a number")

    ends = np.flatnonzero(is_last)
    starts = np.concatenate(([0], ends[:-1] + 1))
    n_chars = ends - starts + 1
    too_long = np.flatnonzero(n_chars > MAX_CHARS_PER_NUMBER)
    if too_long.size:
        return _failed(string_of(ends[too_long[0]]),
                       f"it holds a number longer than {MAX_CHARS_PER_NUMBER} characters")
    values = (codes[starts] & 0x1F).astype(np.int64)
    for k in range(1, MAX_CHARS_PER_NUMBER):
        longer = np.flatnonzero(n_chars > k)
        if not longer.size:
            break
        values[longer] |= (codes[starts[longer] + k] & 0x1F).astype(np.int64) << (5 * k)
    negative = np.flatnonzero(codes[ends] & 0x10)
    values[negative] -= np.left_shift(np.int64(1), 5 * n_chars[negative])
    # bounds[s] = index of string s's first number (the numbers of a string are contiguous).
    bounds = np.searchsorted(ends, char_bounds, side="left")

    # Undo the difference coding: run j (j >= 3) = stored value + run j - 2, i.e. a running sum
    # along the odd runs (from run 1) and along the even runs (from run 2) of each string. Within a
    # string, runs of one parity are every other number of the whole array, so each parity class of
    # the whole array is split into chains starting at runs 0 (alone), 1 and 2 of each string.
    chain_start = np.zeros(values.size + 3, dtype=bool)
    for first in (0, 1, 2):
        chain_start[bounds[:-1][np.diff(bounds) > first] + first] = True
    chain_start = chain_start[:values.size]
    runs = np.empty_like(values)
    for parity in (0, 1):
        part, is_start = values[parity::2], chain_start[parity::2]
        running = np.cumsum(part)
        base = (running - part)[is_start]
        runs[parity::2] = running - base[np.cumsum(is_start) - 1]
    negative_run = np.flatnonzero(runs < 0)
    if negative_run.size:
        return _failed(int(np.searchsorted(bounds, negative_run[0], side="right") - 1),
                       "it decodes to a negative run length")
    return runs, bounds, None


def _failed(index: int, reason: str) -> tuple[np.ndarray, np.ndarray, tuple[int, str]]:
    return np.zeros(0, np.int64), np.zeros(0, np.int64), (index, reason)
