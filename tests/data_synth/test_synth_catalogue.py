"""The class design: manifests agree with the catalogue; feature and target classes are disjoint
but share one visual vocabulary; colour alone does not separate the target classes."""

from __future__ import annotations

import collections

import numpy as np
import pytest
import yaml

from fastsegm.data.manifest import manifests_dir
from fastsegm.data.synth import catalogue as cat
from fastsegm.data.synth.shapes import SHAPES, TEXTURES, circumscribed_radius, inscribed_radius
from fastsegm.data.synth.shapes import shape_mask, texture_weight


def _manifest(name):
    return yaml.safe_load((manifests_dir() / f"{name}.yaml").read_text())


def test_manifests_match_catalogue():
    feature, ycbv, ho3d = _manifest("synth_feature"), _manifest("synth_ycbv"), _manifest("synth_ho3d")
    assert (feature["format"], ycbv["format"], ho3d["format"]) == ("coco", "bop", "ho3d")
    assert feature["classes"] == cat.class_ids(cat.FEATURE_CLASSES)
    assert ycbv["classes"] == cat.class_ids(cat.YCBV_CLASSES)
    assert ho3d["classes"] == cat.class_ids(cat.HO3D_CLASSES)
    assert ho3d["ho3d"]["prefix_classes"] == cat.HO3D_PREFIX_CLASSES
    splits = ho3d["splits"]
    assert tuple(splits["train"]["sequences"]) == cat.HO3D_TRAIN_SEQUENCES
    assert tuple(splits["val"]["sequences"]) == cat.HO3D_VAL_SEQUENCES
    assert tuple(splits["test"]["sequences"]) == cat.HO3D_TEST_SEQUENCES
    assert splits["train"]["stride"] == cat.HO3D_TRAIN_STRIDE
    assert splits["val"]["stride"] == splits["test"]["stride"] == cat.HO3D_EVAL_STRIDE
    assert ycbv["splits"]["train"]["stride"] == cat.YCBV_TRAIN_STRIDE


def test_target_classes_disjoint_from_feature_classes():
    feature = {a.name for a in cat.FEATURE_CLASSES}
    assert not feature & {a.name for a in cat.YCBV_CLASSES}
    assert not feature & {a.name for a in cat.HO3D_CLASSES}
    # ... and no target class is a feature class under another name
    looks = {(a.shape, a.texture, a.colours) for a in cat.FEATURE_CLASSES}
    assert not looks & {(a.shape, a.texture, a.colours) for a in cat.YCBV_CLASSES}


def test_targets_reuse_the_feature_vocabulary():
    for appearance in cat.YCBV_CLASSES:
        assert appearance.shape in {a.shape for a in cat.FEATURE_CLASSES}
        assert appearance.texture in {a.texture for a in cat.FEATURE_CLASSES}


def test_colour_alone_does_not_name_a_target_class():
    palettes = [a.colours for a in cat.YCBV_CLASSES]
    shared = [p for p in palettes if palettes.count(p) > 1]
    assert len(shared) >= 4  # at least two pairs differ only by shape or texture


def test_ho3d_sequences():
    assert set(cat.HO3D_VAL_SEQUENCES) <= set(cat.HO3D_TRAIN_SEQUENCES)
    assert not set(cat.HO3D_TEST_SEQUENCES) & set(cat.HO3D_TRAIN_SEQUENCES)
    assert cat.sequence_class("SBo11") == cat.sequence_class("SB10") == "102_striped_box"
    # Three test sequences of every class (its test images come from three rooms, hands, paths).
    per_class = collections.Counter(cat.sequence_class(s) for s in cat.HO3D_TEST_SEQUENCES)
    assert per_class == {a.name: 3 for a in cat.HO3D_CLASSES}
    with pytest.raises(ValueError, match=r"sequence 'XY3': prefix 'XY' is not one of"):
        cat.sequence_class("XY3")


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_shape_radii(shape):
    grid = np.linspace(-1.3, 1.3, 261)
    u, v = np.meshgrid(grid, grid)
    mask = shape_mask(shape, u, v)
    r = np.hypot(u, v)
    assert mask.any() and not (mask & (r > circumscribed_radius(shape) + 1e-9)).any()
    assert mask[r < inscribed_radius(shape) - 0.02].all()


@pytest.mark.parametrize("texture", TEXTURES)
def test_textures_are_two_tone_except_plain(texture):
    grid = np.linspace(-1, 1, 101)
    u, v = np.meshgrid(grid, grid)
    weight = texture_weight(texture, "disc", u, v, frequency=3.0, phase=0.3)
    inside = shape_mask("disc", u, v)
    values = set(np.unique(weight[inside]).tolist())
    assert values == ({0.0} if texture == "plain" else {0.0, 1.0})


def test_unknown_vocabulary_is_an_error():
    with pytest.raises(ValueError, match="unknown shape 'blob'"):
        shape_mask("blob", np.zeros(1), np.zeros(1))
    with pytest.raises(ValueError, match="unknown texture 'plaid'"):
        texture_weight("plaid", "disc", np.zeros(1), np.zeros(1), 3.0, 0.0)
    with pytest.raises(ValueError, match="class x: unknown colour 'mauve'"):
        cat.Appearance("x", "disc", "plain", ("mauve", "red"))
