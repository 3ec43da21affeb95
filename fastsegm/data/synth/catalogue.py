"""The object classes of the three synthetic sets, built from one visual vocabulary.

Why these classes: the frozen network is pre-trained on the FEATURE-TASK classes and the on-line
heads learn the TARGET-TASK classes from its features, so the two class sets are disjoint but
share the vocabulary. Every shape and every texture of a target class also occurs in the feature
task, in other pairings (a checkered disc is a target class; the feature task has a striped disc
and a checkered box). Within each target set some classes share their two colours and differ only
by shape or texture, so colour alone does not separate them; features that encode shape and
texture do, which is what pre-training should give and a random network should not.

The sequence lists of the HO-3D-like set follow the real one: sequence name = alphabetic prefix +
number, several prefixes may map to one class, and one prefix is a string prefix of another
(`SB` / `SBo`) so that a reader that matches prefixes as substrings is caught.
"""

from __future__ import annotations

import dataclasses

from fastsegm.data.synth.shapes import SHAPES, TEXTURES

#: Named RGB colours of the vocabulary (uint8 values).
COLOURS: dict[str, tuple[int, int, int]] = {
    "red": (200, 40, 40),
    "white": (232, 232, 228),
    "blue": (40, 72, 196),
    "yellow": (232, 198, 40),
    "green": (40, 158, 64),
    "orange": (236, 128, 32),
    "black": (34, 34, 38),
    "purple": (128, 52, 168),
    "cyan": (40, 186, 196),
    "skin": (222, 168, 138),   # the hand of the HO-3D-like sequences, never an object class
}


@dataclasses.dataclass(frozen=True)
class Appearance:
    """What one object class looks like.

    name: class name (the manifest's). shape: a key of `shapes.SHAPES`. texture: one of
    `shapes.TEXTURES`. colours: (first, second) names in `COLOURS`; the texture weight mixes them.
    frequency: texture bands per unit length of the object frame. elongation: base x/y aspect of
    the outline (1 = as the shape is defined).
    """

    name: str
    shape: str
    texture: str
    colours: tuple[str, str]
    frequency: float = 3.0
    elongation: float = 1.0

    def __post_init__(self) -> None:
        if self.shape not in SHAPES or self.texture not in TEXTURES:
            raise ValueError(f"class {self.name}: unknown shape {self.shape!r} or texture {self.texture!r}")
        for colour in self.colours:
            if colour not in COLOURS:
                raise ValueError(f"class {self.name}: unknown colour {colour!r}")


#: FEATURE-TASK classes (synth_feature, COCO category ids 1..10 in this order).
FEATURE_CLASSES: tuple[Appearance, ...] = (
    Appearance("striped_disc", "disc", "stripes", ("red", "white"), 3.0),
    Appearance("checkered_box", "box", "checker", ("blue", "yellow"), 3.0),
    Appearance("dotted_triangle", "triangle", "dots", ("green", "white"), 3.5),
    Appearance("yellow_star", "star", "plain", ("yellow", "yellow")),
    Appearance("blue_ring", "ring", "plain", ("blue", "blue")),
    Appearance("halved_cross", "cross", "halves", ("red", "black")),
    Appearance("gridded_hexagon", "hexagon", "grid", ("purple", "white"), 3.0),
    Appearance("striped_capsule", "capsule", "stripes", ("orange", "black"), 3.5, 1.0),
    Appearance("bordered_crescent", "crescent", "border", ("cyan", "black")),
    Appearance("ringed_diamond", "diamond", "rings", ("green", "yellow"), 4.0),
)

#: YCB-like TARGET-TASK classes (synth_ycbv, BOP obj_id 1..7 in this order).
YCBV_CLASSES: tuple[Appearance, ...] = (
    Appearance("101_checkered_disc", "disc", "checker", ("red", "white"), 3.0),
    Appearance("102_striped_box", "box", "stripes", ("red", "white"), 3.0),
    Appearance("103_orange_triangle", "triangle", "plain", ("orange", "orange")),
    Appearance("104_dotted_hexagon", "hexagon", "dots", ("blue", "yellow"), 3.0),
    Appearance("105_halved_star", "star", "halves", ("green", "black")),
    Appearance("106_bordered_box", "box", "border", ("blue", "yellow")),
    Appearance("107_gridded_capsule", "capsule", "grid", ("purple", "white"), 3.5),
)

#: HO-3D-like TARGET-TASK classes (synth_ho3d ids 1..5): a subset of the YCB-like objects, as the
#: real HO-3D objects are a subset of YCB-Video's; two colour pairs (red/white, blue/yellow) and
#: two boxes, so neither colour nor outline alone names the object.
HO3D_CLASSES: tuple[Appearance, ...] = (
    YCBV_CLASSES[0], YCBV_CLASSES[1], YCBV_CLASSES[3], YCBV_CLASSES[5], YCBV_CLASSES[6],
)

#: HO-3D-like sequence prefix -> class name (two prefixes for the striped box, as ND / MDF are both
#: the power drill in the real set).
HO3D_PREFIX_CLASSES: dict[str, str] = {
    "BX": "106_bordered_box",
    "CD": "101_checkered_disc",
    "DH": "104_dotted_hexagon",
    "GC": "107_gridded_capsule",
    "SB": "102_striped_box",
    "SBo": "102_striped_box",
}

#: Sequences of the HO-3D-like set, in split order. The validation sequences are training
#: sequences (as in the real split); the test sequences are distinct, three a class (the real
#: split has one long sequence a class; short synthetic ones vary less within a sequence).
HO3D_TRAIN_SEQUENCES: tuple[str, ...] = (
    "BX10", "BX11", "CD10", "CD11", "DH10", "DH11", "GC10", "GC11", "SB10", "SBo11")
HO3D_VAL_SEQUENCES: tuple[str, ...] = ("BX11", "CD11", "DH11", "GC11", "SBo11")
HO3D_TEST_SEQUENCES: tuple[str, ...] = (
    "BX14", "CD14", "DH14", "GC14", "SB14", "BX15", "CD15", "DH15", "GC15", "SB15",
    "BX16", "CD16", "DH16", "GC16", "SB16")

#: Split strides of the synthetic manifests (global stride of docs/data_formats.md#split-rules).
YCBV_TRAIN_STRIDE = 5
HO3D_TRAIN_STRIDE = 2
HO3D_EVAL_STRIDE = 5


def class_ids(classes: tuple[Appearance, ...]) -> dict[int, str]:
    """Manifest class map {id: name}, ids 1-based in catalogue order."""
    return {i + 1: appearance.name for i, appearance in enumerate(classes)}


def sequence_class(sequence: str) -> str:
    """Class name of an HO-3D-like sequence: its alphabetic prefix, matched exactly.

    Raises ValueError for a sequence whose prefix is not in HO3D_PREFIX_CLASSES.
    """
    prefix = sequence.rstrip("0123456789")
    if prefix not in HO3D_PREFIX_CLASSES:
        raise ValueError(f"sequence {sequence!r}: prefix {prefix!r} is not one of {sorted(HO3D_PREFIX_CLASSES)}")
    return HO3D_PREFIX_CLASSES[prefix]
