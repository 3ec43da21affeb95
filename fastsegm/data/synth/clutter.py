"""Unannotated clutter: plain-coloured blobs and bars that are no object class.

Real images are full of things nobody labelled (COCO's background stuff, the papers and cables on
a YCB-Video table). The feature task and the tabletop scenes get some too, so that "object" has
to mean one of the vocabulary's shapes with its texture, not "any coloured region": a plain orange
blob is clutter, the plain orange triangle is a class. A blob is the union of a few overlapping
ellipses, a bar a long thin box; both are plain (one colour, any hue).
"""

from __future__ import annotations

import numpy as np

from fastsegm.data.synth.catalogue import Appearance
from fastsegm.data.synth.render import Placement, frame_matrix

BLOB = Appearance("clutter_blob", "disc", "plain", ("white", "white"))
BAR = Appearance("clutter_bar", "box", "plain", ("white", "white"))


def clutter_item(rng: np.random.Generator, centre: tuple[float, float], size: float) -> list[Placement]:
    """One clutter item of about `size` pixels radius at `centre`: the parts to draw, in order.

    A blob (2-3 ellipses of one colour) or a bar (a thin box, 3-6 times longer than wide).
    """
    colour = rng.uniform(20, 235, size=3).astype(np.float32)
    colours = np.stack([colour, colour])
    if rng.random() < 0.6:
        parts = []
        for _ in range(int(rng.integers(2, 4))):
            offset = rng.normal(0.0, 0.35 * size, size=2)
            axes = (float(rng.uniform(0.35, 0.7)), float(rng.uniform(0.2, 0.5)))
            matrix = frame_matrix(size, float(rng.uniform(0, np.pi)), axes)
            parts.append(Placement(BLOB, (centre[0] + offset[0], centre[1] + offset[1]), matrix, colours,
                                   shade=0.1))
        return parts
    length = float(rng.uniform(0.8, 1.3))
    matrix = frame_matrix(size, float(rng.uniform(0, np.pi)), (length, length / rng.uniform(3.0, 6.0)))
    return [Placement(BAR, centre, matrix, colours, shade=0.1)]


def random_clutter(rng: np.random.Generator, count: int, width: int, height: int,
                   size_range: tuple[float, float]) -> list[Placement]:
    """`count` clutter items anywhere in a `width` x `height` image; size_range: radius as a
    fraction of the width. Returns the parts of all items, to draw before the objects."""
    parts = []
    for _ in range(count):
        centre = (float(rng.uniform(0, width)), float(rng.uniform(0, height)))
        parts += clutter_item(rng, centre, float(rng.uniform(*size_range) * width))
    return parts
